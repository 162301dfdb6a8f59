import time, jax, numpy as np, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
from jaxdeploy.rods.spatial import Rod3, Support3, Load3, assemble, solve3
from jaxdeploy.rods.spatial._solve import stability3, sparse_stability3, _split
from jaxdeploy.rods.spatial import _sparse as S
z, x = np.array([0,0,1.0]), np.array([1.0,0,0])
def best(f, *a):
    jax.block_until_ready(f(*a)); ts=[]
    for _ in range(5):
        t=time.perf_counter(); jax.block_until_ready(f(*a)); ts.append(time.perf_counter()-t)
    return min(ts)*1e3
for seg in (8, 16, 32, 64, 128):
    P = np.array([[0,0,0],[1,0,0.0]])
    m = assemble([Rod3(P, np.array([1.0]), normal=z)], [Support3("clamped",0,0,P[0],tangent=x,normal=z)],
                 loads=[Load3(0, 1, np.array([0,0.1,-0.2]))], segments=seg)
    eq = solve3(m, linear_solver="sparse")
    y = S.to_extended(m, eq.x, eq.multipliers, eq.nodes)
    d = jax.jit(lambda mm, xx, ll: stability3(mm, xx, ll))
    s = jax.jit(lambda mm, yy: sparse_stability3(mm, yy))
    sol = jax.jit(lambda mm: solve3(mm, linear_solver="sparse").x)
    print(f"n_x={m.n_x} dense={best(d, m, eq.x, eq.multipliers):.2f} ms sparse={best(s, m, y):.2f} ms  solve(no stab)={best(sol, m):.2f} ms", flush=True)
