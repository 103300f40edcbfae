"""GR(1) specifications, a symbolic synthesizer and an independent controller checker.

Read a spec (:mod:`ltl.slugs`), synthesize (:func:`ltl.synthesis.synthesize`), run or
export the controller (:mod:`ltl.controller`), check it (:func:`ltl.check.check_controller`).
See ``ltl/README.md``. This package does not import ``lang2ltl``.
"""
