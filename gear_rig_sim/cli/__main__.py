"""``python -m gear_rig_sim.cli``: the ``gear-rig-sim`` command."""

import sys

from gear_rig_sim.cli.main import main

sys.exit(main())
