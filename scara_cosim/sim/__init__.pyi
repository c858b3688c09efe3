"""The face of scara_cosim.sim for editors and type checkers; lazy_loader reads its imports."""

from .continuous import (ContinuousResult as ContinuousResult,
                         simulate_continuous as simulate_continuous)
from .fmu_controller import FmuController as FmuController
from .master import (COUPLINGS as COUPLINGS, DEFAULT_DIVERGENCE_BOUND as DEFAULT_DIVERGENCE_BOUND,
                     DEFAULT_DT as DEFAULT_DT, LOOPS as LOOPS, Master as Master,
                     simulate as simulate)
from .metrics import TrackingMetrics as TrackingMetrics, tracking_metrics as tracking_metrics
from .run_result import RunResult as RunResult, Snapshot as Snapshot
from .signal_log import SignalLog as SignalLog

__all__ = ["COUPLINGS", "DEFAULT_DIVERGENCE_BOUND", "DEFAULT_DT", "LOOPS", "ContinuousResult",
           "FmuController", "Master", "RunResult", "SignalLog", "Snapshot", "TrackingMetrics",
           "simulate", "simulate_continuous", "tracking_metrics"]
