"""Every former name of the rods vocabulary runs once: it warns (``DeprecationWarning`` naming the
new spelling) and gives the new name's answer."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxdeploy import _deprecate
from jaxdeploy.results import RESULTS


@pytest.fixture(autouse=True)
def fresh_warnings():
    _deprecate.reset()  # each alias warns once per process: forget earlier uses
    yield


def _rod(**kw):
    from jaxdeploy.rods.spatial import Load3, Rod3, Support3, assemble

    z, x = np.array([0, 0, 1.0]), np.array([1.0, 0, 0])
    P = np.array([[0, 0, 0], [1.0, 0, 0]])
    return assemble([Rod3(P, 1.0, normal=z)], [Support3("clamped", 0, 0, P[0], tangent=x, normal=z)], [],
                    [Load3(0, 1, np.array([0, 0, -0.01]))], **kw)


@pytest.fixture(scope="module")
def spatial():
    """A small model and a state (the layout, random multipliers): the aliases are checked without
    compiling a solve (the solves themselves run in the rods tests)."""
    from jaxdeploy.rods.spatial import initial_guess

    m = _rod(n_segments=3)
    x0 = jnp.asarray(initial_guess(m))
    x = x0 + 0.01 * jnp.arange(m.n_x, dtype=x0.dtype) / m.n_x
    return m, x, jnp.linspace(-1.0, 1.0, m.n_constraints, dtype=x0.dtype)


def test_spatial_solve3_equilibrium3_steps(spatial):
    from jaxdeploy.rods import spatial as sp

    m, x, lam = spatial
    assert sp.solve3.__wrapped__ is sp.solve
    with pytest.raises(ValueError, match="model must be a SpatialModel") as new:
        sp.solve(object())
    with pytest.warns(DeprecationWarning, match="solve3 is deprecated: use jaxdeploy.rods.spatial.solve"):
        with pytest.raises(ValueError, match="model must be a SpatialModel") as old:
            sp.solve3(object())
    assert str(old.value) == str(new.value)
    with pytest.warns(DeprecationWarning, match="Equilibrium3"):
        from jaxdeploy.rods.spatial import Equilibrium3
    assert Equilibrium3 is sp.Equilibrium
    z = jnp.zeros(())
    eq = sp.Equilibrium(y=x, nodes=sp.nodes(m, x), result=RESULTS.successful, iterations=jnp.asarray(7), residual=z,
                        stable=None, min_eigenvalue=None, mode=None, x=x, multipliers=lam, frames=sp.frames(m, x),
                        energy=z, max_axial_strain=z)
    with pytest.warns(DeprecationWarning, match="use Equilibrium.iterations"):
        assert int(eq.steps) == int(eq.iterations) == 7


def test_spatial_segments_keyword():
    with pytest.warns(DeprecationWarning, match=r"n_segments="):
        old = _rod(segments=3)
    new = _rod(n_segments=3)
    assert old.n_edges == new.n_edges == 3
    np.testing.assert_array_equal(np.asarray(old.h), np.asarray(new.h))
    with pytest.raises(ValueError, match="got both"):
        _rod(segments=3, n_segments=5)


def test_spatial_argument_orders(spatial):
    from jaxdeploy.rods.spatial import constraints, energy, lagrangian

    m, x, lam = spatial
    with pytest.warns(DeprecationWarning, match=r"energy\(x, model\)"):
        assert float(energy(x, m)) == float(energy(m, x))
    with pytest.warns(DeprecationWarning, match=r"constraints\(x, model\)"):
        np.testing.assert_array_equal(np.asarray(constraints(x, m)), np.asarray(constraints(m, x)))
    with pytest.warns(DeprecationWarning, match=r"lagrangian\(x, lam, model, mu\)"):
        assert float(lagrangian(x, lam, m)) == float(lagrangian(m, x, lam))


def test_scene3d_names_and_assemble_scene3d():
    from jaxdeploy.rods import assemble
    from jaxdeploy.rods.spatial import scene as S
    from jaxdeploy.rods.core.stiffness import ConstantStiffness

    for old, new in {"Element3": "Element", "Supply3": "Supply", "JointSpec3": "Joint",
                     "SupportSpec3": "Support", "LoadSpec3": "PointLoad"}.items():
        with pytest.warns(DeprecationWarning, match=f"{old} is deprecated: use .*{new}"):
            assert getattr(S, old) is getattr(S, new)
    sc = S.Scene3D([S.Element("r", [[0, 0, 0], [1, 0, 0]], "p", ConstantStiffness(1.0))], [S.Supply("p", 0.0)],
                   supports=[S.Support("c", "clamped", "r", 0, [0, 0, 0], tangent=[1, 0, 0])])
    with pytest.warns(DeprecationWarning, match="assemble_scene3d"):
        old = S.assemble_scene3d(sc, segments=3)
    new = assemble(sc, n_segments=3)
    np.testing.assert_array_equal(np.asarray(old.q_ref), np.asarray(new.q_ref))


def test_planar_residual_norm_and_lagrangian_order():
    from jaxdeploy.rods.planar import discrete as R
    from jaxdeploy.rods.planar.solve import Equilibrium
    from jaxdeploy.rods.planar.scene import Element, PointLoad, Scene, Supply, Support
    from jaxdeploy.rods.core.stiffness import ConstantStiffness

    sc = Scene([Element("c", 0.2, "P", ConstantStiffness(1e-3))], [Supply("P", 0.0)],
               supports=[Support("A", "clamped", "c", 0.0, (0.0, 0.0))],
               loads=[PointLoad("F", "c", 1.0, (0.0, -1e-3))])
    m = R.assemble(sc, 4)
    y = R.initial_guess(m) + 0.01
    eq = Equilibrium(y=y, nodes=R.node_positions(m, R.split_state(m, y)[0]), result=RESULTS.successful,
                     iterations=jnp.asarray(3), residual=jnp.asarray(2e-12), stable=jnp.asarray(False),
                     min_eigenvalue=None, mode=None)
    with pytest.warns(DeprecationWarning, match="residual_norm"):
        assert float(eq.residual_norm) == float(eq.residual) == 2e-12
    q, lam, mu = R.split_state(m, y)
    with pytest.warns(DeprecationWarning, match=r"lagrangian\(q, lam, mu, model\)"):
        assert float(R.lagrangian(q, lam, mu, m)) == float(R.lagrangian(m, q, lam, mu))


def test_gridshell_deploy():
    """``deploy`` is ``solve_gridshell`` under its former name: same function, same refusal (the
    solve itself runs in tests/test_rods_gridshell.py)."""
    from jaxdeploy.rods import gridshell as G

    assert G.deploy.__wrapped__ is G.solve_gridshell
    with pytest.raises(ValueError, match="shell must be a Gridshell") as new:
        G.solve_gridshell(object())
    with pytest.warns(DeprecationWarning, match="use jaxdeploy.rods.gridshell.solve_gridshell"):
        with pytest.raises(ValueError, match="shell must be a Gridshell") as old:
            G.deploy(object())
    assert str(old.value) == str(new.value)
