"""inversim: planar multibody simulation of a body being turned upside down by a machine.

Layers, each importing only those below it:

* :mod:`inversim.engine` -- the constrained multibody engine (numba core);
* :mod:`inversim.models` -- ready models (the paper's live-bird inverter, chain4...);
* :mod:`inversim.analysis` -- sweeps, sensitivity, flock studies, validation tools;
* :mod:`inversim.interfaces` -- command line, plots.

:mod:`inversim.units` and :mod:`inversim.io` are shared helpers below them all.
"""

__version__ = "0.1.0"
