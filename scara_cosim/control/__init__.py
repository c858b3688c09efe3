"""Control layer: the controller interface, the control laws and their registry."""

__all__: list[str] = []
