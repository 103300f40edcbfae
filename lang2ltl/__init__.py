"""lang2ltl: from spoken-style robot instructions to verified controllers on a simulated Baxter.

Pipeline (one package per side, data flowing one way as typed values):
text -> parse -> groundings -> GR(1) spec (``ltl``) -> controller -> check -> sim (``sim``).
"""
import os as _os

# BLAS threads: the matrices here are small and the machines shared; a thread pool per
# process only contends (L-BFGS ran 2.7x slower with the default pool on 2 cores).
# Takes effect when lang2ltl is imported before numpy; a user's own setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
