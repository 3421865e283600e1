"""The compiled model of a robot: the ctypes binding of the library that :mod:`modelgen` builds."""
from .binding import CompiledFunction, Model, array_address, load_model

__all__ = ["CompiledFunction", "Model", "load_model", "array_address"]
