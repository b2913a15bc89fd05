/* gear_anchor.c: a plain C anchor of the paper's "new" gear model (the speed baseline of issue 31
 * and an independent check of the package's physics).
 *
 * Paper: "Dynamic analysis for a pair of spur gears with translational motion due to bearing
 * deformation" (shared/paper/); equation numbers are the paper's. Written from the paper and
 * docs/model.md only, not from the package's kernel.
 *
 * Model: q = (x1, y1, th1, x2, y2, th2); pinion centre at the origin, gear centre at (d, 0);
 * no eccentricity, no brake, no faults; drive torque M on th1 (eq. 11). The mesh deformation is
 * eq. 5 with the PHYSICAL sign of its translational part (the package's default
 * mesh.sign_convention: physical; docs/model.md): the mesh force pushes the centres apart.
 * Mesh stiffness: the square wave of Fig. 4 (two pairs, k_two, for the first m_p - 1 of each
 * mesh cycle, one pair, k_one, for the rest), the cycle being the pinion's mesh phase
 * N1 th1 / 2 pi (eq. 7's t/T_m); m_p from eq. 6 at the present centre distance.
 * Time integration: Newmark average acceleration (beta = 1/4, gamma = 1/2) with a fixed-point
 * corrector a <- M^-1 (f - N(q(a), v(a))) (eq. 27), iterated until the change of the
 * accelerations is below tol relative to them; the stiffness is taken at the end of the step,
 * changes of contact are not located inside the step (the scheme is first order there).
 *
 * Usage: gear_anchor KEY=VALUE ...   (every key of KEYS below is required; SI units, radians)
 * Output on stdout, KEY=VALUE lines: ns_per_step (clock_gettime over the timed integration),
 * steps, iterations_per_step, unconverged_steps, samples, and over the samples (the states
 * at every `every`-th step, as the package's output blocks) of the timed run's second half:
 * means of delta, mesh force, contact ratio,
 * pressure angle, dtheta1, and the RMS and standard deviation of delta.
 * A refused input: one line on stderr, exit 2.
 *
 * Build: cc -O3 -o gear_anchor gear_anchor.c -lm
 */
#define _POSIX_C_SOURCE 199309L
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const double TWO_PI = 6.283185307179586476925286766559;

typedef struct {
    double m1, I1, k1, c1, ct1, R1, A1, N1; /* pinion: mass, inertia, bearing k, c, torsional c, radii, teeth */
    double m2, I2, k2, c2, ct2, R2, A2;     /* gear */
    double d, pb, k_one, k_two, c_m, M;     /* centre distance, base pitch, mesh stiffness/damping, torque */
    double dt, tol, max_iterations, settle, duration, every;
    double q0[6], v0[6];
} Rig;

/* The keys of the command line, in the order of Rig's fields. */
static const char *const KEYS[] = {
    "m1", "I1", "k1", "c1", "ct1", "R1", "A1", "N1",
    "m2", "I2", "k2", "c2", "ct2", "R2", "A2",
    "d", "pb", "k_one", "k_two", "c_m", "M",
    "dt", "tol", "max_iterations", "settle", "duration", "every",
    "x1", "y1", "th1", "x2", "y2", "th2", "dx1", "dy1", "dth1", "dx2", "dy2", "dth2",
};
#define N_KEYS (sizeof KEYS / sizeof KEYS[0])

/* The mesh at one configuration. */
typedef struct {
    double delta;  /* mesh deformation, m (eq. 5, physical sign) */
    double g[6];   /* its gradient d delta / dq (eqs. 19-26, physical sign) */
    double ell;    /* d' sin(alpha): the line of action between the base circles, m */
    double dprime; /* centre distance d', m (eq. 2) */
    double mp;     /* contact ratio (eq. 6) */
} MeshState;

static void refuse(const char *what)
{
    fprintf(stderr, "gear_anchor: %s\n", what);
    exit(2);
}

/* Eqs. 2-6, 19-26. With cx = x2 - x1 + d, cy = y2 - y1:
 *   d' = sqrt(cx^2 + cy^2) (2), cos(alpha) = (R1 + R2)/d' (3), psi = atan(cy/cx) (4), so
 *   sin(alpha - psi) = (ell cx - Rb cy)/d'^2, cos(alpha - psi) = (Rb cx + ell cy)/d'^2,
 *   ell = sqrt(d'^2 - Rb^2) = d' sin(alpha), Rb = R1 + R2.
 * Eq. 5's translational part P = (x2 - x1) sin(alpha - psi) + (y2 - y1) cos(alpha - psi);
 * the physical sign takes delta = -P + R1 th1 + R2 th2. P's gradient by the chain rule as in
 * eqs. 19-22: dP/dcx = sin(phi) + [(x2 - x1) cos(phi) - (y2 - y1) sin(phi)] dphi/dcx, phi = alpha - psi,
 * with d alpha/dcx = Rb cx/(d'^2 ell) (24), d psi/dcx = -cy/d'^2 (26), and the same in cy
 * (d alpha/dcy = Rb cy/(d'^2 ell) (25), d psi/dcy = cx/d'^2 (26)); d/dx2 = d/dcx = -d/dx1. */
static int mesh_geometry(const Rig *r, const double q[6], MeshState *m)
{
    const double rb = r->R1 + r->R2;
    const double cx = q[3] - q[0] + r->d, cy = q[4] - q[1];
    const double dp2 = cx * cx + cy * cy;
    if (!(dp2 > rb * rb)) {
        return 0; /* the pressure angle of eq. 3 no longer exists */
    }
    const double ell = sqrt(dp2 - rb * rb);
    const double s = (ell * cx - rb * cy) / dp2; /* sin(alpha - psi) */
    const double c = (rb * cx + ell * cy) / dp2; /* cos(alpha - psi) */
    const double dx = q[3] - q[0], dy = q[4] - q[1];
    const double lever = dx * c - dy * s;
    const double dphi_dcx = (rb * cx / ell + cy) / dp2;
    const double dphi_dcy = (rb * cy / ell - cx) / dp2;
    const double dp_dcx = s + lever * dphi_dcx;
    const double dp_dcy = c + lever * dphi_dcy;
    m->delta = -(dx * s + dy * c) + r->R1 * q[2] + r->R2 * q[5];
    m->g[0] = dp_dcx;
    m->g[1] = dp_dcy;
    m->g[2] = r->R1; /* eq. 23 */
    m->g[3] = -dp_dcx;
    m->g[4] = -dp_dcy;
    m->g[5] = r->R2;
    m->ell = ell;
    m->dprime = sqrt(dp2);
    /* Eq. 6, the line of action at the present centre distance: d' sin(alpha) = ell. */
    m->mp = (sqrt(r->A1 * r->A1 - r->R1 * r->R1) + sqrt(r->A2 * r->A2 - r->R2 * r->R2) - ell) / r->pb;
    return 1;
}

/* Fig. 4: two pairs for the first m_p - 1 of each mesh cycle of the pinion, one pair after. */
static double mesh_stiffness(const Rig *r, double th1, double mp)
{
    if (mp <= 1.0) {
        return r->k_one;
    }
    if (mp >= 2.0) {
        return r->k_two;
    }
    const double phase = r->N1 * th1 / TWO_PI;
    return phase - floor(phase) < mp - 1.0 ? r->k_two : r->k_one;
}

/* Eqs. 12-18 (with eq. 15's and 17's typos corrected, docs/model.md) at eps = 0, i.e. eq. 27
 * with the diagonal mass matrix M = diag(m1, m1, I1, m2, m2, I2): from Lagrange's equation (12)
 * on T (8), V (9), F (10), Q (11), with k_m a prescribed function (no dk_m/dq term),
 *   m_i x_i'' + c_i x_i' + k_i x_i + F_m delta_{,x_i} = 0   (13, 14, 16, 17)
 *   I_i th_i'' + ct_i th_i' + F_m R_i = Q_i                 (15, 18)
 * where F_m = k_m delta + c_m delta' and delta' = sum_j delta_{,q_j} q_j' (the c_m term of eq. 10).
 * Returns the mesh force F_m (N) and fills a = q''. */
static double acceleration(const Rig *r, const double q[6], const double v[6], const MeshState *m,
                           double km, double a[6])
{
    double ddelta = 0.0;
    for (int i = 0; i < 6; i++) {
        ddelta += m->g[i] * v[i];
    }
    const double f = km * m->delta + r->c_m * ddelta;
    a[0] = -(r->c1 * v[0] + r->k1 * q[0] + f * m->g[0]) / r->m1;
    a[1] = -(r->c1 * v[1] + r->k1 * q[1] + f * m->g[1]) / r->m1;
    a[2] = (r->M - r->ct1 * v[2] - f * m->g[2]) / r->I1;
    a[3] = -(r->c2 * v[3] + r->k2 * q[3] + f * m->g[3]) / r->m2;
    a[4] = -(r->c2 * v[4] + r->k2 * q[4] + f * m->g[4]) / r->m2;
    a[5] = (-r->ct2 * v[5] - f * m->g[5]) / r->I2;
    return f;
}

/* Squared norm of an acceleration in m/s^2: the angular ones times their base radius. */
static double norm2(const Rig *r, const double a[6])
{
    const double t1 = a[2] * r->R1, t2 = a[5] * r->R2;
    return a[0] * a[0] + a[1] * a[1] + t1 * t1 + a[3] * a[3] + a[4] * a[4] + t2 * t2;
}

typedef struct {
    double q[6], v[6], a[6];
    long iterations, unconverged;
} State;

/* One Newmark step (beta = 1/4, gamma = 1/2) with the fixed-point corrector. 0: bad geometry. */
static int newmark_step(const Rig *r, State *s)
{
    const double dt = r->dt, b = 0.25 * dt * dt, h = 0.5 * dt;
    double qp[6], vp[6], q1[6], v1[6], a1[6], a2[6];
    MeshState m;
    for (int i = 0; i < 6; i++) {
        qp[i] = s->q[i] + dt * s->v[i] + b * s->a[i]; /* predictor: dt^2 (1/2 - beta) = beta dt^2 */
        vp[i] = s->v[i] + h * s->a[i];                /* dt (1 - gamma) = gamma dt */
        a1[i] = s->a[i];
    }
    const double tol2 = r->tol * r->tol;
    int converged = 0;
    for (long it = 0; it < (long)r->max_iterations; it++) {
        for (int i = 0; i < 6; i++) {
            q1[i] = qp[i] + b * a1[i];
            v1[i] = vp[i] + h * a1[i];
        }
        if (!mesh_geometry(r, q1, &m)) {
            return 0;
        }
        acceleration(r, q1, v1, &m, mesh_stiffness(r, q1[2], m.mp), a2);
        s->iterations++;
        double change[6];
        for (int i = 0; i < 6; i++) {
            change[i] = a2[i] - a1[i];
            a1[i] = a2[i];
        }
        if (norm2(r, change) <= tol2 * norm2(r, a2)) {
            converged = 1;
            break;
        }
    }
    s->unconverged += !converged;
    for (int i = 0; i < 6; i++) {
        s->q[i] = qp[i] + b * a1[i];
        s->v[i] = vp[i] + h * a1[i];
        s->a[i] = a1[i];
    }
    return 1;
}

static void parse(int argc, char **argv, Rig *r)
{
    double *fields = (double *)r; /* Rig is N_KEYS doubles, in KEYS order */
    int seen[N_KEYS] = {0};
    char message[256];
    if (sizeof(Rig) != N_KEYS * sizeof(double)) {
        refuse("internal: the key table does not match the parameters");
    }
    for (int k = 1; k < argc; k++) {
        const char *eq = strchr(argv[k], '=');
        size_t n = eq ? (size_t)(eq - argv[k]) : 0;
        size_t j = 0;
        while (j < N_KEYS && !(eq && strlen(KEYS[j]) == n && strncmp(KEYS[j], argv[k], n) == 0)) {
            j++;
        }
        if (j == N_KEYS) {
            snprintf(message, sizeof message, "unknown argument '%.60s' (expected KEY=VALUE)", argv[k]);
            refuse(message);
        }
        char *end;
        errno = 0;
        double value = strtod(eq + 1, &end);
        if (end == eq + 1 || *end != '\0' || errno != 0 || !isfinite(value)) {
            snprintf(message, sizeof message, "%s: not a finite number ('%.60s')", KEYS[j], eq + 1);
            refuse(message);
        }
        fields[j] = value;
        seen[j] = 1;
    }
    for (size_t j = 0; j < N_KEYS; j++) {
        if (!seen[j]) {
            snprintf(message, sizeof message, "missing %s=VALUE", KEYS[j]);
            refuse(message);
        }
    }
    if (!(r->m1 > 0 && r->I1 > 0 && r->m2 > 0 && r->I2 > 0 && r->pb > 0 && r->d > r->R1 + r->R2)) {
        refuse("masses, inertias and base pitch must be positive and d > R1 + R2");
    }
    if (!(r->dt > 0 && r->tol > 0 && r->max_iterations >= 1 && r->duration > 0 && r->settle >= 0 && r->every >= 1)) {
        refuse("dt, tol, duration must be positive, max_iterations and every >= 1, settle >= 0");
    }
}

static double seconds_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    Rig r;
    parse(argc, argv, &r);
    State s = {{0}, {0}, {0}, 0, 0};
    MeshState m;
    memcpy(s.q, r.q0, sizeof s.q);
    memcpy(s.v, r.v0, sizeof s.v);
    if (!mesh_geometry(&r, s.q, &m)) {
        refuse("the start state has no pressure angle (d' <= R1 + R2)");
    }
    acceleration(&r, s.q, s.v, &m, mesh_stiffness(&r, s.q[2], m.mp), s.a); /* consistent q'' */
    const long settle = lround(r.settle / r.dt), steps = lround(r.duration / r.dt), every = lround(r.every);
    for (long k = 0; k < settle; k++) {
        if (!newmark_step(&r, &s)) {
            refuse("the centre distance fell to R1 + R2 while settling");
        }
    }
    /* Samples as the package's output blocks: the states at steps j * every, j = 0 .. n - 1 (the
     * run's last state is not one); statistics over the second half, j >= n - n/2. */
    const long n_samples = steps / every, first = n_samples - n_samples / 2;
    const long iterations0 = s.iterations, unconverged0 = s.unconverged;
    double sum_delta = 0, sum_delta2 = 0, sum_force = 0, sum_mp = 0, sum_alpha = 0, sum_w1 = 0;
    long samples = 0;
    const double start = seconds_now();
    for (long k = 1; k <= steps; k++) {
        if (!newmark_step(&r, &s)) {
            refuse("the centre distance fell to R1 + R2");
        }
        if (k % every == 0 && k / every >= first && k / every < n_samples) {
            double a[6];
            mesh_geometry(&r, s.q, &m);
            const double f = acceleration(&r, s.q, s.v, &m, mesh_stiffness(&r, s.q[2], m.mp), a);
            sum_delta += m.delta;
            sum_delta2 += m.delta * m.delta;
            sum_force += f;
            sum_mp += m.mp;
            sum_alpha += acos((r.R1 + r.R2) / m.dprime); /* eq. 3 */
            sum_w1 += s.v[2];
            samples++;
        }
    }
    const double elapsed = seconds_now() - start;
    const double n = samples > 0 ? (double)samples : NAN;
    const double mean = sum_delta / n;
    printf("ns_per_step=%.6g\n", elapsed / (double)steps * 1e9);
    printf("steps=%ld\n", steps);
    printf("iterations_per_step=%.6g\n", (double)(s.iterations - iterations0) / (double)steps);
    printf("unconverged_steps=%ld\n", s.unconverged - unconverged0);
    printf("samples=%ld\n", samples);
    printf("delta_mean=%.17g\n", mean);
    printf("delta_rms=%.17g\n", sqrt(sum_delta2 / n));
    printf("delta_std=%.17g\n", sqrt(fmax(sum_delta2 / n - mean * mean, 0.0)));
    printf("force_mean=%.17g\n", sum_force / n);
    printf("contact_ratio_mean=%.17g\n", sum_mp / n);
    printf("pressure_angle_mean=%.17g\n", sum_alpha / n);
    printf("dtheta1_mean=%.17g\n", sum_w1 / n);
    return 0;
}
