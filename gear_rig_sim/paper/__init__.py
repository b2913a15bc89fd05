"""The paper itself: its figures and numbers regenerated (``reproduce``) and the slow NumPy
implementation of the same step (``reference``) that checks the kernels."""
