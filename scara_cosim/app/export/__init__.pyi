"""The face of scara_cosim.app.export for editors and type checkers; lazy_loader reads its imports."""

from .controller_slave import (ScaraController as ScaraController,
                               spec_from_config as spec_from_config)
from .fmus import (controller_spec as controller_spec, export_controller as export_controller,
                   export_reference as export_reference)
from .reference_slave import ScaraReference as ScaraReference
from .ssp import export_ssp as export_ssp

__all__ = ["ScaraController", "ScaraReference", "controller_spec", "export_controller",
           "export_reference", "export_ssp", "spec_from_config"]
