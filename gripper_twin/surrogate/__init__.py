"""Field → finger-response surrogate precomputed from the FE solver (build, table, query)."""
from .spec import FingerDesign, SurrogateSpec
from .table import SurrogateTable, load, default_table_path
from .query import Surrogate, SurrogateSlice

__all__ = ["FingerDesign", "SurrogateSpec", "SurrogateTable", "Surrogate", "SurrogateSlice", "load", "default_table_path"]
