"""multibody: FlatModel -> FlatModel, the 3D rigid-body stage (see multibody_lagrange).

The implementation builds the equations of motion with sympy, which takes
about a second to import; it is loaded only for models with MultiBody parts,
so every other model compiles without that cost.
"""
from __future__ import annotations

from .ir.flat import FlatModel


def multibody(flat: FlatModel) -> FlatModel:
    if not flat.multibody_parts:
        return flat
    from .multibody_lagrange import run
    return run(flat)
