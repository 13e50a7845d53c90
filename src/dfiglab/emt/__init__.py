"""Time-domain (EMT, averaged converter) simulator of the DFIG + RSC + PLL on a weak grid.

``kernels`` holds the numba time loop, ``model`` the state layout, parameter packing and
the seam data types, ``simulate`` the Python API. See ``docs/simulator.md``.
"""

from dfiglab.emt.model import (
    Injection,
    RecordWindow,
    SimEvent,
    SimOptions,
    TimeSeries,
    Tone,
)
from dfiglab.emt.simulate import (
    SimulationDivergedError,
    SimulationResult,
    StationaryRecord,
    simulate_case,
    simulate_scenario,
)

__all__ = ["Injection", "RecordWindow", "SimEvent", "SimOptions", "TimeSeries", "Tone",
           "SimulationDivergedError", "SimulationResult", "StationaryRecord",
           "simulate_case", "simulate_scenario"]
