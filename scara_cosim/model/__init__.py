"""Model layer: plant parameters, kinematics, the nominal dynamics and the reference trajectory."""

__all__: list[str] = []
