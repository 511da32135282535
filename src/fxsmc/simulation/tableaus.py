"""The explicit Runge-Kutta methods of the loop, as data (Butcher tableaus).

The fixed-step loop (:func:`._loop.run_fixed`) runs a step generated from these arrays
(:mod:`._stages`), the adaptive one (:func:`._loop.run_dopri5`) its stages from them; no method
is unrolled by hand. ``tests/test_numerics.py``
checks every tableau against the order conditions of its order.

Layout: ``C[s]`` the node of stage s, ``A[s, l]`` (l < s) its coefficients, and the weights as
integer numerators ``B`` over one denominator ``B_DENOMINATOR`` (RK4's 1, 2, 2, 1 over 6), so that
the update is dt / 6 (k0 + 2 k1 + 2 k2 + k3), summed in that order. The generated step has the
coefficients as literals and leaves out the zero ones of A, so a stage costs what a hand-written
one does.
"""

from __future__ import annotations

import numpy as np

# Euler: one stage. The loop runs it semi-implicitly (velocity first, then the position with the
# new velocity: the symplectic Euler of a second-order system), the integrator of "euler".
EULER_C = np.array([0.0])
EULER_A = np.zeros((1, 1))
EULER_B = np.array([1.0])
EULER_B_DENOMINATOR = 1.0
EULER_ORDER = 1

# the classical fourth-order method
RK4_C = np.array([0.0, 0.5, 0.5, 1.0])
RK4_A = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [0.5, 0.0, 0.0, 0.0],
    [0.0, 0.5, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])
RK4_B = np.array([1.0, 2.0, 2.0, 1.0])
RK4_B_DENOMINATOR = 6.0
RK4_ORDER = 4
RK4_STAGES = RK4_C.size

# Dormand-Prince 5(4), first same as last (Dormand and Prince 1980; Hairer, Nørsett and Wanner,
# Solving ODEs I, Table II.5.2): the 5th-order weights are the last row of A
DOPRI5_C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0])
DOPRI5_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
])
# error weights: 5th-order minus embedded 4th-order solution
DOPRI5_E = np.array([71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0,
                     -1.0 / 40.0])
# dense output (Hairer, Nørsett and Wanner, DOPRI5 "contd5")
DOPRI5_D = np.array([-12715105075.0 / 11282082432.0, 0.0, 87487479700.0 / 32700410799.0,
                     -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0,
                     69997945.0 / 29380423.0])
DOPRI5_ORDER = 5

#: (name, C, A, B / B_DENOMINATOR, order) of every fixed tableau, for the order-condition test
FIXED = (
    ("euler", EULER_C, EULER_A, EULER_B / EULER_B_DENOMINATOR, EULER_ORDER),
    ("rk4", RK4_C, RK4_A, RK4_B / RK4_B_DENOMINATOR, RK4_ORDER),
)
