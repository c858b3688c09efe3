"""The face of scara_cosim.sim for editors and type checkers; lazy_loader reads its imports."""

from .continuous import (ContinuousResult as ContinuousResult,
                         simulate_continuous as simulate_continuous)
from .fmu_controller import FmuController as FmuController
from .master import (DEFAULT_DIVERGENCE_BOUND as DEFAULT_DIVERGENCE_BOUND,
                     DEFAULT_DT as DEFAULT_DT, Master as Master, simulate as simulate)
from .metrics import TrackingMetrics as TrackingMetrics, tracking_metrics as tracking_metrics
from .run_result import RunResult as RunResult, Snapshot as Snapshot
from .signal_log import SignalLog as SignalLog
from .steppers import STEPPERS as STEPPERS

__all__ = ["DEFAULT_DIVERGENCE_BOUND", "DEFAULT_DT", "STEPPERS", "ContinuousResult",
           "FmuController", "Master", "RunResult", "SignalLog", "Snapshot", "TrackingMetrics",
           "simulate", "simulate_continuous", "tracking_metrics"]
