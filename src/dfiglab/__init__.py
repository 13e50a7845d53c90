"""dfiglab: impedance-based stability analysis and time-domain simulation of a DFIG with
rotor-side vector control and PLL on a weak grid, after Xiong et al., "Impedance Reshaping
Method of DFIG System Based on Compensating Rotor Current Dynamic to Eliminate PLL Influence".
"""

from dfiglab.admittance import admittance_alphabeta, admittance_dq, admittance_parts_alphabeta
from dfiglab.operating import NoOperatingPointError, OperatingPoint, operating_point
from dfiglab.params import PAPER_CASE, Case, ParameterError, load_case, with_overrides
from dfiglab.response import FrequencyResponse

__version__ = "0.1.0"

__all__ = [
    "Case", "PAPER_CASE", "ParameterError", "load_case", "with_overrides",
    "OperatingPoint", "NoOperatingPointError", "operating_point",
    "FrequencyResponse", "admittance_dq", "admittance_alphabeta", "admittance_parts_alphabeta",
    "__version__",
]
