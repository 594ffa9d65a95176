"""voronav: zero-shot object navigation with Reduced Voronoi Graphs."""

import os

# The pipeline multiplies many small matrices per frame (rays by a 3x3 rotation); OpenBLAS
# threads make those slower, not faster, and fight with parallel evaluation workers.
# Users who import numpy first, or set the variable themselves, keep their choice.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
