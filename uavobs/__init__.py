"""uavobs: distributional-observability trajectory planning for bearing-only localization."""

from typing import TYPE_CHECKING

from uavobs.scenario import Scenario

if TYPE_CHECKING:  # what a type checker sees; at run time they are imported on first use
    from uavobs.simulation import Run, simulate

__version__ = "0.1.0"
__all__ = ["Scenario", "simulate", "Run", "__version__"]

if not TYPE_CHECKING:  # hidden from type checkers, so that a misspelt name is an error

    def __getattr__(name: str):
        # the closed loop pulls in pymoo; imported on first use so `import uavobs` stays light
        if name in ("simulate", "Run"):
            from uavobs import simulation

            return getattr(simulation, name)
        raise AttributeError(f"module 'uavobs' has no attribute {name!r}")

    def __dir__() -> list[str]:
        # the lazy names too, so that tab completion and help() offer uavobs.simulate
        return sorted({*globals(), *__all__})
