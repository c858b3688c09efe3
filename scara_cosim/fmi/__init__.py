"""FMI layer: locating and building the FMU, and its co-simulation and model-exchange adapters."""

__all__: list[str] = []
