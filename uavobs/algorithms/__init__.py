"""Multi-objective algorithms as pymoo ``Algorithm`` subclasses, and their registry."""

from typing import TYPE_CHECKING

from uavobs.algorithms.moedo import MOEDO
from uavobs.algorithms.ncmowoa import NCMOWOA
from uavobs.algorithms.registry import (
    ALGORITHMS,
    PAPER_ALGORITHMS,
    default_termination,
    get_algorithm,
)

if TYPE_CHECKING:  # what a type checker sees; at run time imported on first use
    from uavobs.algorithms.mopso import MOPSO
else:  # hidden from type checkers, so that a misspelt name is an error

    def __getattr__(name: str):
        if name == "MOPSO":
            from uavobs.algorithms.mopso import MOPSO

            return MOPSO
        raise AttributeError(f"module 'uavobs.algorithms' has no attribute {name!r}")


__all__ = [
    "NCMOWOA",
    "MOPSO",
    "MOEDO",
    "get_algorithm",
    "default_termination",
    "ALGORITHMS",
    "PAPER_ALGORITHMS",
]
