"""FE model of the NiTi/MAE bi-layer cantilever (paper eq. 1–8), dimensionless units h = 1, G_MAE = 1.

:class:`Cantilever` is the 2-D plane-strain model, :class:`Finger3D` the finite-width one; :func:`make_finger`
returns the one that ``model.solver.dimension`` asks for.
"""
from .params import Geometry, MAEParams, Model, NiTiParams, SolverSettings
from .program import LoadState, Program, Segment, load_program, paper_program
from .solver import Cantilever, run_program
from .finger3d import Finger3D, make_finger

__all__ = ["Geometry", "MAEParams", "Model", "NiTiParams", "SolverSettings", "LoadState", "Program", "Segment",
           "load_program", "paper_program", "Cantilever", "run_program", "Finger3D", "make_finger"]
