"""An independent plain-NumPy/SciPy Maxwell construction for a closed-end Gent tube.

Written the way a user without jaxdeploy would: closed-form stresses, ``brentq`` for every
root and ``quad`` for the equal-area integrals of seed Eq. (1). Used by the tests as an
independent check and by ``benchmarks/bench_bulging.py`` as the baseline.
Dimensionless: ``p = P R / (mu H)``, ``v = l1^2 l2``.
"""

from __future__ import annotations

import math

from scipy.integrate import quad
from scipy.optimize import brentq, minimize_scalar


class GentClosedTube:
    def __init__(self, jm: float, xtol: float = 1e-14, rtol: float = 1e-15, quad_eps: float = 1e-13):
        self.jm = jm
        self.xtol = xtol
        self.rtol = rtol
        self.eps = quad_eps

    # ---- uniform states --------------------------------------------------------------
    @staticmethod
    def l2(l1):
        return math.sqrt(0.25 * (l1**2 + math.sqrt(l1**4 + 8.0 / l1**2)))

    def dwdi1(self, l1, l2):
        i1 = l1**2 + l2**2 + 1.0 / (l1 * l2) ** 2
        return 0.5 / (1.0 - (i1 - 3.0) / self.jm)

    def w(self, l1, l2):
        i1 = l1**2 + l2**2 + 1.0 / (l1 * l2) ** 2
        return -0.5 * self.jm * math.log1p(-(i1 - 3.0) / self.jm)

    def p_hoop(self, l1, l2):
        w1 = 2.0 * self.dwdi1(l1, l2) * (l1 - 1.0 / (l1**3 * l2**2))
        return w1 / (l1 * l2)

    def p(self, l1):
        return self.p_hoop(l1, self.l2(l1))

    def v(self, l1):
        return l1**2 * self.l2(l1)

    def dvdl1(self, l1, h=1e-6):
        return (self.v(l1 + h) - self.v(l1 - h)) / (2 * h)

    def lock(self):
        f = lambda l1: l1**2 + self.l2(l1) ** 2 + 1.0 / (l1 * self.l2(l1)) ** 2 - 3.0 - self.jm
        return brentq(f, 1.0 + 1e-12, math.sqrt(3.0 + self.jm), xtol=self.xtol, rtol=self.rtol)

    def extrema(self):
        if getattr(self, "_ext", None) is None:
            self._ext = self._extrema()
        return self._ext

    def _extrema(self):
        top = self.lock() * (1 - 1e-9)
        r1 = minimize_scalar(lambda x: -self.p(x), bounds=(1.0, 3.0), method="bounded", options={"xatol": 1e-12})
        r2 = minimize_scalar(self.p, bounds=(r1.x, top * 0.999), method="bounded", options={"xatol": 1e-12})
        return r1.x, -r1.fun, r2.x, r2.fun, top

    # ---- free Maxwell construction by equal areas ------------------------------------
    def _branches(self, pp, lpk, lva, top):
        lu = brentq(lambda x: self.p(x) - pp, 1.0, lpk, xtol=self.xtol, rtol=self.rtol)
        lb = brentq(lambda x: self.p(x) - pp, lva, top, xtol=self.xtol, rtol=self.rtol)
        return lu, lb

    def area(self, pp, l_from, l_to):
        f = lambda x: (self.p(x) - pp) * self._dv(x)
        return quad(f, l_from, l_to, epsabs=self.eps, epsrel=self.eps, limit=200)[0]

    def _dv(self, l1):
        # exact dv/dl1 of v = l1^2 l2(l1) with l2^2 = (l1^2 + s)/4, s = sqrt(l1^4 + 8/l1^2)
        s = math.sqrt(l1**4 + 8.0 / l1**2)
        l2 = math.sqrt(0.25 * (l1**2 + s))
        dl2 = (2 * l1 + (4 * l1**3 - 16.0 / l1**3) / (2 * s)) / (8 * l2)
        return 2 * l1 * l2 + l1**2 * dl2

    def maxwell_free(self):
        lpk, ppk, lva, pva, top = self.extrema()

        def h(pp):
            lu, lb = self._branches(pp, lpk, lva, top)
            return self.area(pp, lu, lb)

        pp = brentq(h, pva * (1 + 1e-12), ppk * (1 - 1e-12), xtol=self.xtol, rtol=self.rtol)
        lu, lb = self._branches(pp, lpk, lva, top)
        return dict(p_peak=ppk, lambda_peak=lpk, p_prop=pp, lu=lu, lb=lb, drop=(ppk - pp) / ppk)

    # ---- shelled constructions --------------------------------------------------------
    def contact_l2(self, ls, p):
        """Sliding reading: axial balance dw/dl2 = p ls^2 / 2 at l1 = ls."""

        def f(l2):
            w2 = 2.0 * self.dwdi1(ls, l2) * (l2 - 1.0 / (ls**2 * l2**3))
            return w2 - 0.5 * p * ls**2

        c = 3.0 + self.jm - ls**2
        hi = math.sqrt(0.5 * (c + math.sqrt(max(c**2 - 4.0 / ls**2, 0.0)))) * (1 - 1e-12)
        return brentq(f, 0.5 * ls**-0.5, hi, xtol=self.xtol, rtol=self.rtol)

    def maxwell_shell(self, ls, model="sliding", free=None):
        """Equal areas along the shelled path; ``model`` 'sliding' or 'wall'."""
        lpk, ppk, lva, pva, top = self.extrema()
        free = free or self.maxwell_free()
        if ls <= lpk:
            return dict(p_prop=self.p(ls), drop=0.0)
        if ls >= free["lb"]:
            return dict(p_prop=free["p_prop"], drop=free["drop"])
        vs, ps = self.v(ls), self.p(ls)

        def h(pp):
            lu = brentq(lambda x: self.p(x) - pp, 1.0, lpk, xtol=self.xtol, rtol=self.rtol)
            a = self.area(pp, lu, ls)
            if model == "sliding":
                # int (p - pp) dv_c = (pp - ps) vs - int_{ps}^{pp} v_c(p) dp  (by parts)
                vc = lambda q: ls**2 * self.contact_l2(ls, q)
                a += (pp - ps) * vs - quad(vc, ps, pp, epsabs=self.eps, epsrel=self.eps)[0]
            return a

        pp = brentq(h, max(ps, free["p_prop"]) * (1 + 1e-13), ppk * (1 - 1e-13), xtol=self.xtol, rtol=self.rtol)
        return dict(p_prop=pp, drop=(ppk - pp) / ppk)
