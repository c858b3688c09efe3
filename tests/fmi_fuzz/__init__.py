"""The fuzzer of FMI 2.0 call sequences: its ctypes binding, FMI rules, oracle, calls and child-process runner."""
