"""etde: event-triggered density evolution for control loops over shared
CSMA networks, from Python.

One function per command of the ``etde`` CLI (``evolve``, ``thresholds``,
``majorize``, ``region``, ``design``, ``simulate``), each taking a job as a
dict of TOML keys, a TOML string or a path (``None``: the command's
built-in default), plus ``overrides`` in the sweep files' dotted-key
syntax, ``threads`` and ``progress``. They run the CLI's own code and
return a :class:`Result` holding every dataset of the CLI's HDF5 file as a
numpy array under the same path. ``sweep`` runs a local batch and merges
it; ``open`` reads any etde HDF5 file back.

>>> import etde
>>> r = etde.thresholds(overrides={"system.A": 1.3})
>>> r["thresholds/delta"].dtype
dtype('float64')
>>> bool((r.thresholds.delta > 0).all())
True
>>> try:
...     etde.evolve(overrides={"system.noise_cov": -1.0})
... except etde.JobError as e:
...     print(e.key)
system.noise_cov
"""

from . import _etde
from ._api import commands, design, evolve, majorize, open, rate, region, run, simulate, sweep, thresholds
from ._errors import JobError, NumericalError
from ._result import Figure, Group, Result

__version__: str = _etde.__version__

__all__ = [
    "evolve", "thresholds", "majorize", "region", "design", "simulate", "sweep", "open", "commands", "run", "rate",
    "Result", "Group", "Figure", "JobError", "NumericalError", "__version__",
]
