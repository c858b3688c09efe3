"""The face of scara_cosim.app for editors and type checkers; lazy_loader reads its imports."""

from . import (cli as cli, export as export, report_page as report_page,
               reproduction as reproduction, results as results)
from .export.fmus import (controller_spec as controller_spec,
                          export_controller as export_controller,
                          export_reference as export_reference)
from .export.ssp import export_ssp as export_ssp
from .report_page.sections import write_report as write_report
from .reproduction.phases import run_reproduction as run_reproduction

__all__ = ["cli", "controller_spec", "export", "export_controller", "export_reference",
           "export_ssp", "report_page", "reproduction", "results", "run_reproduction",
           "write_report"]
