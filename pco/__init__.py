"""pco: DeepPCO (Wang et al., IROS 2019) as notebooks backed by a small package.

The one entry point a notebook needs::

    import pco
    cfg = pco.setup_notebook()
"""

from __future__ import annotations

from pco import exercises  # the exercises' checks: pco.exercises.check("06.1", answer, ...)
from pco.config.profile import Config, ConfigError, load_config
from pco.notebook import setup_notebook

__version__ = "0.1.0"
__all__ = ["Config", "ConfigError", "exercises", "load_config", "setup_notebook", "__version__"]
