"""Kind codes of the compiled core, in one leaf module that imports nothing.

The compiled loop chooses a plant model, a signal shape, an integrator or reports an outcome by
an integer code, so that one compiled loop serves every configuration. Every code lives here,
once; ``tests/test_layouts.py`` checks that the codes of each family are unique.
"""

# plant models (fxsmc.plants): how the compiled loop evaluates M(q), C(q, q̇) q̇, G(q)
PLANT_TWO_LINK = 1  # closed form of eq. (68)
PLANT_ROBOT = 2  # rigid-body algorithms over a packed Pinocchio model
PLANT_USER = 3  # a user's compiled terms function (fxsmc.plugins)

# time signals (fxsmc.signals): references q_d(t) and disturbances τ_d(t)
SIGNAL_ZERO = 0
SIGNAL_SERIES = 1  # offset + Σ a·exp(λt) + Σ b·sin(ωt + φ)
SIGNAL_TABLE = 2  # samples of y, ẏ, ÿ on a uniform grid
SIGNAL_QUINTIC = 3  # rest-to-rest quintic from start to goal, then hold

# terms of a series signal
TERM_EXP = 0
TERM_SIN = 1

# integrators (fxsmc.simulation)
INTEGRATOR_EULER = 0  # semi-implicit Euler
INTEGRATOR_RK4 = 1
INTEGRATOR_DOPRI5 = 2  # adaptive Dormand-Prince 5(4)

# velocity measurement (fxsmc.simulation.sensors)
VELOCITY_TRUE = 0
VELOCITY_DIFFERENCE = 1

# outcome of a run (and of a law evaluation: a law returns STATUS_OK or STATUS_LAW_FAILED)
STATUS_OK = 0
STATUS_NONFINITE = 1  # the state became NaN or inf
STATUS_LIMIT = 2  # |q| or |q̇| exceeded the divergence limit
STATUS_SINGULAR = 3  # M(q) of the true plant is not positive definite
STATUS_MAX_STEPS = 4  # the adaptive integrator gave up
STATUS_LAW_FAILED = 5  # the law could not be evaluated (e.g. a singular nominal M0)
STATUS_TORQUE_NONFINITE = 6  # the law returned a NaN or infinite torque
STATUS_REFERENCE_NONFINITE = 7  # the reference q_d(t) is not finite

FAMILIES = {
    "plant": ("PLANT_",),
    "signal": ("SIGNAL_",),
    "term": ("TERM_",),
    "integrator": ("INTEGRATOR_",),
    "velocity": ("VELOCITY_",),
    "status": ("STATUS_",),
}
