"""Control layer: the controller interface, the control laws and their registry."""
