"""The controller's design: Theorem 1 LMI synthesis of K, its solver-independent verification, the
legs' effective inertia and geometric stiffness it accounts for, and the committed result (``gains.json``).

``python -m fmu.synthesize`` (:mod:`fmu.design.cli`) designs the paper platform into the committed gains;
``stewart-design PLATFORM.yaml --out DIR`` (``python -m fmu.design``, :mod:`fmu.design.platform_cli`) designs,
verifies and exports the controller for any platform file (:mod:`fmu.design.platform`). The design studies behind
the defaults are in fmu/DESIGN_NOTES.md.
"""
