"""Independent truths the tests hold the FMU to: the reference plant and the exact stick/slip decision."""
