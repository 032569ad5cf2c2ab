"""The paper's two-wheel robot: parameters, model, saturation augmentation, scenarios, sweeps.

    p = nfoc.twr.parameters("ev3", M=0.7)        # a RobotSpec, fields overridable
    plant = nfoc.twr.model(p)                     # Eq. (3), an nfoc.SdcPlant
    aug = nfoc.twr.augment(plant, 48.0)           # Section 4.3's saturation augmentation
    r = nfoc.twr.run(nfoc.twr.Scenario("nfoc"), pitch_deg=60)
    nfoc.twr.range(nfoc.twr.Scenario("loc"))      # as `nfoc range --dt 1e-3 --json`
    nfoc.twr.range(nfoc.twr.Scenario("loc"), dt=None)  # as `nfoc range --json` (halving dt)

Angles are degrees at this interface (as in the paper), SI inside the arrays.
"""
from ._nfoc.twr import (  # noqa: F401
    RobotParameters,
    RobotSpec,
    SaturationAugmentedPlant,
    Scenario,
    TwrModel,
    basin,
    montecarlo,
    preset,
    preset_names,
    range,
    run,
    saturation_schedule,
    uncertain,
)

#: Section 4.2's weights: Q = diag{20, 1, 1, 1, 5}, R = 10 I.
Q_PAPER = (20.0, 1.0, 1.0, 1.0, 5.0)
R_PAPER = (10.0, 10.0)

#: The paper's runs as (Scenario keyword arguments, initial pitch in degrees), by figure. Figure 6
#: runs at dt = 0.1 ms, as `nfoc reproduce` does: at 1 ms the run from 87.2 deg falls over (the
#: range at 1 ms is narrower; README, "nfoc range" step ladder).
PAPER_RUNS = {
    "figure6": (dict(controller="nfoc"), 87.2, dict(dt=1e-4)),  # NFOC from 87.2 deg
    "figure11_loc": (dict(controller="loc"), 5.0, {}),
    "figure11_nfoc": (dict(controller="nfoc"), 5.0, {}),
    "figure12_loc": (dict(controller="loc"), 65.7, {}),  # LOC's limit
    "figure13": (dict(controller="loc"), 65.8, {}),      # LOC just beyond it
    "figure14": (dict(controller="nfoc"), 65.8, {}),
    "figure19": (dict(controller="nfoc", saturation="maxon"), 88.0, dict(dt=1e-4)),
    "figure20_loc": (dict(controller="loc", saturation="maxon"), 56.3, {}),
    "figure20_nfoc": (dict(controller="nfoc", saturation="maxon"), 56.3, {}),
    "figure22": (dict(controller="nfoc", saturation="maxon", uncertain=True), 77.6, {}),
}


def parameters(name="ev3", **overrides):
    """A built-in robot ('ev3', 'nxtway-gs') as a RobotSpec, with fields overridden (SI)."""
    spec = preset(name)
    for key, value in overrides.items():
        if not hasattr(spec, key):
            from ._nfoc import InputError
            raise InputError(f"{key}: not a robot parameter")
        setattr(spec, key, value)
    spec.resolve()  # validates every field now, naming the bad one
    return spec


def model(params="ev3"):
    """Eq. (3) for a RobotSpec, RobotParameters or preset name."""
    if isinstance(params, str):
        params = preset(params)
    return TwrModel(params)


def augment(plant, limit, direction=None):
    """Section 4.3's saturation augmentation of any plant: limit in the input's units (V)."""
    if isinstance(limit, str):
        limit = {"ev3": 8.3, "maxon": 48.0}[limit]
    return SaturationAugmentedPlant(plant, limit, direction)


def paper_run(name, **kwargs):
    """One of PAPER_RUNS: twr.run(Scenario(...), pitch, ...); kwargs override its run settings."""
    scenario_kwargs, pitch, run_kwargs = PAPER_RUNS[name]
    return run(Scenario(**scenario_kwargs), pitch, **{**run_kwargs, **kwargs})
