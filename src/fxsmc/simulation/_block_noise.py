"""The noise source of the sensor and actuator blocks: one Gaussian draw of the run's stream
(:mod:`._noise`) as a compiled call, and the same draws in C for the exported example loop."""

from __future__ import annotations

from .._jit import kernel
from ._noise import CHANNELS, draw


@kernel
def noise_draw(key, j, channel, i, n):
    """:func:`._noise.draw` as a call, not inlined: inlined, the draws' code (not run when the noise
    is off) sat in the loop's hot path and slowed it."""
    return draw(key, j, channel, i, n)


def noise_c(key: int) -> str:
    """The C of :func:`._noise.draw` for the stream ``key`` (``noise(j, channel, i)``)."""
    return f"""static uint64_t mix(uint64_t z)
{{
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}}

/* the standard normal draw of joint i on a channel at control instant j (Box-Muller) */
static double noise(long j, int channel, int i)
{{
    const uint64_t golden = UINT64_C(0x9E3779B97F4A7C15), key = UINT64_C({key});
    const uint64_t base = key + golden * (2u * (uint64_t)(((long long)j * {CHANNELS} + channel) * N + i));
    const double u1 = (double)((mix(base + golden) >> 11) + 1u) * 0x1p-53;
    const double u2 = (double)(mix(base + 2u * golden) >> 11) * 0x1p-53;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}}"""
