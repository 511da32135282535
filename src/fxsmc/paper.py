"""The paper's numbers, in one place: every module that needs one imports it from here.

Sai, Xu et al., *Chattering-free Fast Fixed-time Sliding Mode Control for Uncertain Robotic
Manipulators*. Where the printed text is ambiguous or wrong, the reading chosen is explained in
``docs/paper-notes.md`` under the item number given here.
"""

from __future__ import annotations

import math
from types import MappingProxyType

#: Table 1: gains of FCFSMC (eqs. 25-35) and Fixed TSMC (70) in Section 4. K0, K1, K2 are
#: multiples of the identity; m1, m2 bound the eigenvalues of M^-1(q) (eq. 36, paper-notes item 6).
TABLE1 = MappingProxyType(dict(p=0.5, q=1.5, r=1.2, k=1.0, K0=2.0, K1=2.0, K2=2.0, b0=12.0, b1=2.2, b2=2.8,
                               m1=0.09, m2=0.2, delta=0.01))
#: Remark 11: the boundary layer of eq. (67) used in every simulation
S0 = 5e-3
#: Section 4.2: the SFSMC (71) gains the paper gives; its others are Table 1's
SFSMC_SECTION4 = MappingProxyType(dict(K3=5.0, K4=5.0, v1=2.5, v2=0.5, delta2=0.3, beta=1.9))
#: Section 4.2: the NFTSMC (72) gains Γ1 = diag(2, 2), Γ2 = diag(5/3, 5/3), M1 = M2 = 2
NFTSMC_SECTION4 = MappingProxyType(dict(Gamma1=2.0, Gamma2=5.0 / 3.0, M1=2.0, M2=2.0))

#: Section 4: the true two-link arm of eq. (68)
ARM_TRUE = MappingProxyType(dict(l1=1.0, l2=0.8, m1=0.5, m2=1.5, I1=5.0, I2=5.0, g=9.81))
#: Section 4: the nominal arm (1.2 x the true masses and inertias, paper-notes item 8)
ARM_NOMINAL = MappingProxyType(dict(l1=1.0, l2=0.8, m1=0.6, m2=1.8, I1=6.0, I2=6.0, g=9.81))

#: Section 4: initial state of every run of Table 3 (q̇(0) = 0)
Q0 = (1.0, 1.5)
DQ0 = (0.0, 0.0)
#: Section 4: the fixed integration step of the Simulink runs (s)
DT = 1e-5
#: Table 3: |e_i| below this counts as settled (rad)
SETTLING_THRESHOLD = 1e-4
#: Table 2: initial positions I1-I8 (I1 starts on the reference, q_d(0) = [0.2, 2.0]);
#: its "initial error" column is q_d(0) - q(0) (paper-notes item 4)
TABLE2 = MappingProxyType({
    "I1": (0.20, 2.00), "I2": (0.50, 1.80), "I3": (0.75, 1.65), "I4": (1.00, 1.50),
    "I5": (1.25, 1.25), "I6": (1.50, 1.00), "I7": (1.75, 0.75), "I8": (2.00, 0.50),
})
#: Section 4.2: the two readings of the disturbance's high-frequency term (paper-notes item 2)
DISTURBANCE_FREQUENCIES = MappingProxyType({"200pi": 200.0 * math.pi, "200": 200.0})

#: Section 5: the experiment's loop and gains
EXPERIMENT = MappingProxyType(dict(
    control_period=5e-3, encoder_bits=17, torque_limit=(157.0, 54.0),
    b0=18.0, b1=5.0, b2=8.0, m1=1.3, m2=2.1, K=1.2, k=1.0,  # FCFSMC and Fixed TSMC: K0 = K1 = K2 = 1.2 I
    sfsmc_K3=2.0, sfsmc_K4=2.0,
    pd_kp=(200.0, 200.0), pd_kd=(100.0, 80.0),  # eq. (75)
))
