"""Visualisation of lsoslam runs.

The submodules import their optional dependencies themselves, so importing this package is
cheap: ``lsoslam.viz.rerun`` needs rerun-sdk (``pip install 'lsoslam[viz]'``).
"""
