"""nfoc from Python: nonlinear freezing optimal control (SDRE) with python-control's names.

    X, L, G = nfoc.care(A, B, Q, R)         # as control.care
    K, S, E = nfoc.lqr(A, B, Q, R)          # as control.lqr
    Wc = nfoc.ctrb(A, B)                    # as control.ctrb

Plants: nfoc.SdcPlant (subclass it or pass callables), the robot in nfoc.twr. Controllers:
nfoc.NfocController, nfoc.LinearController. Runs: nfoc.simulate.
"""
from ._nfoc import (  # noqa: F401
    Controller,
    InputError,
    LinearController,
    NfocController,
    RiccatiError,
    SdcPlant,
    SimulationResult,
    WeightSchedule,
    care,
    ctrb,
    lqr,
    simulate,
)

from . import twr  # noqa: E402,F401

__all__ = [
    "Controller", "InputError", "LinearController", "NfocController", "RiccatiError",
    "SdcPlant", "SimulationResult", "WeightSchedule", "care", "ctrb", "lqr", "simulate", "twr",
]
