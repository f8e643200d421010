"""NumPy 2 compatibility for motmetrics 1.4.0; imported before motmetrics is used."""

import numpy as np

# motmetrics 1.4.0 builds its IoU distance with np.asfarray, which NumPy 2.0 removed.
if not hasattr(np, "asfarray"):
    np.asfarray = lambda a, dtype=np.float64: np.asarray(a, dtype=dtype)
