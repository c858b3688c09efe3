"""Results read back: any result folder as typed records (``load_results``), and two of them compared.

The names load their module on first use (lazy_loader, from the stub __init__.pyi beside
this file), so that a run, ``--help`` and a Dask worker import only what they use.
"""

import lazy_loader

__getattr__, __dir__, __all__ = lazy_loader.attach_stub(__name__, __file__)
