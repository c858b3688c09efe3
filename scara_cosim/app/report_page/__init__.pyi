"""The face of scara_cosim.app.report_page for editors and type checkers; lazy_loader reads its imports."""

from .data import REPORT_FIGURES as REPORT_FIGURES, collect_report_data as collect_report_data
from .differences import differences_section as differences_section
from .sections import (build_report as build_report, docs_page as docs_page,
                       write_report as write_report)

__all__ = ["REPORT_FIGURES", "build_report", "collect_report_data", "differences_section",
           "docs_page", "write_report"]
