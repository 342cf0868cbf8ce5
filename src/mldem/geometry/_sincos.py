"""sin and cos of one float64 angle together, for numba kernels: about 4x cheaper than libm.

``sincos(x)`` reduces x by the nearest multiple k of pi/2 (Cody-Waite, pi/2
split into three parts, exact for |k| < 2^21, i.e. |x| < 3e6 rad), evaluates
the Taylor series of sin and cos on |r| <= pi/4 (truncation below 5e-17) and
picks the quadrant with selects, not branches, so that loops calling it can
vectorize. It is within 2 ulp of libm (tests/test_ml_sincos.py). Its fast-math
flags leave out reassociation, which would undo the reduction; LLVM keeps the
flags per instruction when it inlines the call into a kernel compiled with
fastmath=True.
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numba
import numpy as np

_HALF_PI = Decimal("1.57079632679489661923132169163975144209858469968755291048747229615")


def _split(value: Decimal, parts: int, bits: int) -> list[float]:
    """``value`` as a sum of ``parts`` floats, all but the last of ``bits`` significant bits."""
    out = []
    with localcontext() as ctx:
        ctx.prec = 80
        for i in range(parts):
            f = float(value)
            if i < parts - 1:
                m, e = math.frexp(f)
                f = math.ldexp(math.floor(m * 2.0**bits) / 2.0**bits, e)
            out.append(f)
            value -= Decimal(f)
    return out


_P1, _P2, _P3 = _split(_HALF_PI, 3, 32)  # 32-bit parts: k * part is exact for |k| < 2^21
_INV_HALF_PI = float(1 / _HALF_PI)
_S1, _S2, _S3, _S4, _S5, _S6, _S7 = ((-1) ** k / math.factorial(2 * k + 1) for k in range(1, 8))
_C1, _C2, _C3, _C4, _C5, _C6, _C7, _C8 = ((-1) ** k / math.factorial(2 * k) for k in range(1, 9))


@numba.njit(cache=True, nogil=True, fastmath={"nnan", "ninf", "nsz", "arcp", "contract"})
def sincos(x):
    """(sin x, cos x) of a float64 angle x (rad), |x| < 3e6."""
    k = np.floor(x * _INV_HALF_PI + 0.5)
    r = ((x - k * _P1) - k * _P2) - k * _P3  # |r| <= pi/4
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * (_S6 + z * _S7))))))
    c = 1.0 + z * (
        _C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * (_C6 + z * (_C7 + z * _C8))))))
    )
    quadrant = k - 4.0 * np.floor(k * 0.25)  # 0, 1, 2, 3
    odd = quadrant == 1.0 or quadrant == 3.0
    sign_sin = 1.0 - 2.0 * (quadrant >= 2.0)
    sign_cos = 1.0 - 2.0 * (quadrant == 1.0 or quadrant == 2.0)
    return (c if odd else s) * sign_sin, (s if odd else c) * sign_cos


@numba.njit(cache=True, nogil=True)
def sincos_array(x, sin_out, cos_out):
    """``sincos`` of every element of x (n,) into sin_out, cos_out (n,)."""
    for i in range(len(x)):
        sin_out[i], cos_out[i] = sincos(x[i])


@numba.njit(cache=True, nogil=True, inline="always")
def sincos_any(x):
    """``sincos`` for |x| < 3e6 rad, libm's sin and cos beyond (any float64 angle; the
    branch is always taken one way in a simulation's rows, so it costs nothing measurable,
    but it keeps loops that call this from vectorizing: those call ``sincos``)."""
    if abs(x) < 3e6:
        return sincos(x)
    return np.sin(x), np.cos(x)
