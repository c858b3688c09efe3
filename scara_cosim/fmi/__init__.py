"""FMI layer: locating and building the FMU, and its co-simulation and model-exchange adapters."""
