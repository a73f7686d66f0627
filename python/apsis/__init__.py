"""apsis from Python: fuel-optimal orbit-raise campaigns for LEO spacecraft.

Bindings of the apsis Rust library (PyO3). Each function runs the command of the
same name of the ``apsis`` binary on a problem and returns what that command's
``--format json`` prints, as a dict, with the bulk data as NumPy arrays:

>>> import apsis
>>> p = apsis.load("problems/fermi-2022-appendix-a.toml")     # or a dict, same schema
>>> eph = apsis.propagate(p)["ephemeris"]                        # epoch: datetime64[ns] UTC
>>> mc = apsis.montecarlo("problems/fermi-2022-appendix-a-mc.toml", trials=50)
>>> mc["trial_table"]["mean_sma_km"].std()

Every function takes ``output=`` (a folder for the command's files; default a
temporary folder removed after the call) and ``progress=`` (a callable given a dict
per report: ``kind="trials"`` with ``label``, ``done``, ``total``, or
``kind="optimizer"`` with the optimizer's ``event``). The GIL is released while the
library works; Ctrl-C raises ``KeyboardInterrupt`` (a Monte Carlo or an optimization
stops at its next trial or iteration). Errors are ``apsis.ApsisError`` and its
subclasses (``InputError`` with ``context``, ``key`` and ``value``; ``exit_code`` is
the command line's).
"""

from ._apsis import (  # noqa: F401
    ApsisError,
    InputError,
    NumericalError,
    Problem,
    ReentryError,
    __version__,
    eol,
    evaluate,
    load,
    montecarlo,
    montecarlo_merge,
    optimize,
    propagate,
    target,
)

__all__ = [
    "ApsisError",
    "InputError",
    "NumericalError",
    "Problem",
    "ReentryError",
    "eol",
    "evaluate",
    "load",
    "montecarlo",
    "montecarlo_merge",
    "optimize",
    "propagate",
    "target",
]
