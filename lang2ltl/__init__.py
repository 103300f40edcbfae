"""lang2ltl: from spoken-style robot instructions to verified controllers on a simulated Baxter.

Pipeline (one package per side, data flowing one way as typed values):
text -> parse -> groundings -> GR(1) spec (``ltl``) -> controller -> check -> sim (``sim``).
"""
__version__ = "0.1.0"
