"""Counter-based random draws: each a pure function of (seed, instant, link, component).

The network faults draw their noise and message losses here, and ``fleet.c`` computes
the same draws bit for bit (``fm_uniform``, ``fm_normal``), so a faulty run's draws do not
depend on the engine, on the order in which a controller consumes them, or on what was
drawn before. The generator is splitmix64 (Steele, Lea and Flood, "Fast splittable
pseudorandom number generators", OOPSLA 2014) applied to the key one part at a time; a
uniform takes the top 53 bits; a normal is Box-Muller's cosine branch of two uniforms.
Only integer arithmetic, one ``log``, one ``cos`` and one ``sqrt`` of the C library are
involved, which Python's ``math`` calls too.
"""

from __future__ import annotations

import math

__all__ = ["splitmix64", "uniform", "normal", "NETWORK_STREAM"]

_MASK = (1 << 64) - 1
NETWORK_STREAM = 0x6E6574  # "net": keeps the network's draws apart from any other stream of the same seed


def splitmix64(x: int) -> int:
    """One splitmix64 output for state ``x`` (unsigned 64-bit)."""
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def uniform(seed: int, instant: int, link: int, component: int) -> float:
    """A uniform draw in [0, 1) for one key (every part a non-negative integer)."""
    x = splitmix64((seed ^ NETWORK_STREAM) & _MASK)
    for part in (instant, link, component):
        x = splitmix64(x ^ (part & _MASK))
    return (x >> 11) * 2.0**-53


def normal(seed: int, instant: int, link: int, pair: int) -> float:
    """A standard normal draw for one key, from uniforms at components 2 pair + 1 and 2 pair + 2."""
    u1 = uniform(seed, instant, link, 2 * pair + 1)
    u2 = uniform(seed, instant, link, 2 * pair + 2)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)
