"""FE model of the NiTi/MAE bi-layer cantilever (paper eq. 1–8), dimensionless units h = 1, G_MAE = 1."""
from .params import Geometry, MAEParams, Model, NiTiParams, SolverSettings
from .program import LoadState, Program, Segment, load_program, paper_program
from .solver import Cantilever, run_program

__all__ = ["Geometry", "MAEParams", "Model", "NiTiParams", "SolverSettings", "LoadState", "Program", "Segment",
           "load_program", "paper_program", "Cantilever", "run_program"]
