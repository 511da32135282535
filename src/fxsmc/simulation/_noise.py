"""Gaussian noise as a pure function of (stream key, counter), for the sensor and actuator.

A draw is addressed by its run's key and by what it is (control instant, channel, joint), not
by the order in which a generator is called, so that a batch gives every run its own stream,
reproducible and independent of how the runs are spread over threads. NumPy's generators are
sequential objects that the compiled parallel loop cannot index this way, so the draws are a
counter-based construction: the splitmix64 finaliser (Steele, Lea and Flood, OOPSLA 2014) on the
counter, two 53-bit uniforms, and the Box-Muller transform. ``tests/test_hardware.py`` checks the
moments and independence of the draws.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import inline_kernel

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_ONE, _TWO = np.uint64(1), np.uint64(2)
_ULP53 = 2.0**-53
_TWO_PI = 2.0 * math.pi

#: noise channels of a control instant
CHANNEL_Q, CHANNEL_DQ, CHANNEL_TAU = 0, 1, 2
CHANNELS = 3


@inline_kernel
def _mix(z):
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@inline_kernel
def stream_key(seed, run):
    """The key of run ``run``'s stream under ``seed`` (both integers >= 0)."""
    return _mix(_mix(np.uint64(seed) + _GOLDEN) ^ (np.uint64(run) * _M2 + _ONE))


@inline_kernel
def gaussian(key, counter):
    """A standard normal draw, a function of (key, counter) alone."""
    base = key + _GOLDEN * (_TWO * np.uint64(counter))
    u1 = float((_mix(base + _GOLDEN) >> _S11) + _ONE) * _ULP53  # in (0, 1]: log(u1) is finite
    u2 = float(_mix(base + _TWO * _GOLDEN) >> _S11) * _ULP53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


@inline_kernel
def draw(key, j, channel, i, n):
    """The draw of joint i on ``channel`` at control instant j."""
    return gaussian(key, (j * CHANNELS + channel) * n + i)
