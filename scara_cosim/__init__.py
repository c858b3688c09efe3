"""scara-cosim: co-simulation of the Bosch SR-800 SCARA plant FMU with Python controllers.

The names load their module on first use (lazy_loader, from the stub __init__.pyi beside
this file): ``import scara_cosim`` loads no layer, and ``load_results`` the application's
reader only when it is asked for.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach_stub(__name__, __file__)
#: The package's version; pyproject.toml reads it from here (setuptools' dynamic attr).
__version__ = "0.1.0"
