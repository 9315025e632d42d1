"""The dual-mesh P1 problem of the exact 2-D solve (rheoflow/solvers/dual_mesh.py; docs/physics.md section
4b): its balance is the gradient of the convex energy, its Jacobian the balance's derivative, and its
stiffness the FV scheme's five-point Laplacian away from the walls and the free surface; the first two
also in the split-bottom cell's (r, z)."""
from pathlib import Path

import numpy as np
import pytest

from rheoflow.config import load_config
from rheoflow.solvers.dual_mesh import DualMesh, unsupported
from rheoflow.solvers.exact import Multiplier, ProximalSystem
from rheoflow.solvers.operators import Discretization

HEAP = Path(__file__).resolve().parents[1] / "configs" / "heap" / "jop2006_fig3.yaml"


def heap_problem(cells=(8, 10)):
    cfg = load_config(HEAP, [f"solver.cells={list(cells)}"])
    law = cfg.build_rheology()
    geometry = cfg.geometry.cls(cfg.geometry.params, cfg.material)
    return geometry.problem_at(law, list(cells), 22.6, cfg.geometry.params.width), law


SPLIT = HEAP.parents[1] / "split_bottom" / "mu_i_fenistein.yaml"


def split_bottom_problem(cells=(10, 6)):
    """The split-bottom cell in (r, z) (physics.md 4b, cylindrical): the unknown omega, d_T = r_T grad omega_T."""
    cfg = load_config(SPLIT, [f"solver.cells={list(cells)}"])
    law = cfg.build_rheology()
    return cfg.geometry.cls(cfg.geometry.params, cfg.material).problem(law, list(cells)), law


@pytest.fixture(scope="module")
def state():
    return _state(*heap_problem())


@pytest.fixture(scope="module")
def split_state():
    return _state(*split_bottom_problem(), scale=1.0)


def _state(problem, law, scale=0.05):
    op = DualMesh(problem)
    prox = ProximalSystem(op, law)
    rng = np.random.default_rng(1)
    # a multiplier and a velocity that leave some triangles rigid and yield the others
    level = prox.level(1e-3 * law.material.shear_rate_scale)
    level = Multiplier(law, level.r, 0.8 * prox.tau_y * rng.uniform(-1, 1, (2, op.n_elements)), level.scale)
    u = scale * rng.uniform(0, 1, op.n_cells)
    q, _, _, yielded = prox.project(level, op.gradient(u))
    assert 0 < yielded.sum() < len(yielded)
    return problem, op, prox, level, u


@pytest.mark.parametrize("scene", ["state", "split_state"])
def test_the_balance_is_minus_the_gradient_of_the_energy(scene, request):
    _, op, prox, level, u = request.getfixturevalue(scene)
    R = prox.residual(u, level)
    rng = np.random.default_rng(2)
    for _ in range(3):
        v = rng.normal(size=op.n_cells)
        h = 1e-7 * np.linalg.norm(u) / np.linalg.norm(v)
        slope = (prox.energy(u + h * v, level) - prox.energy(u - h * v, level)) / (2 * h)
        assert slope == pytest.approx(-R @ v, rel=1e-5)


@pytest.mark.parametrize("scene", ["state", "split_state"])
def test_the_jacobian_is_the_derivative_of_the_balance(scene, request):
    _, op, prox, level, u = request.getfixturevalue(scene)
    _, J = prox.residual_and_jacobian(u, level)
    rng = np.random.default_rng(3)
    v = rng.normal(size=op.n_cells)
    h = 1e-7 * np.linalg.norm(u) / np.linalg.norm(v)
    fd = (prox.residual(u + h * v, level) - prox.residual(u - h * v, level)) / (2 * h)
    assert np.linalg.norm(J @ v - fd) < 1e-5 * np.linalg.norm(fd)
    assert abs(J - J.T).max() < 1e-12 * abs(J).max()  # the Hessian of a convex energy (negated)


def test_the_stiffness_is_the_five_point_laplacian_away_from_walls_and_surface(state):
    problem, op, *_ = state
    one = np.ones(op.n_elements)
    K = op.jacobian(one, one, 0 * one, np.zeros((2, op.n_elements))).toarray()
    L = Discretization.build(problem).diffusion()[0].toarray()
    ny, nz = (a.cells for a in problem.axes)
    # off the walls y = 0, z = 0 and the free surface; the symmetry plane's mirror nodes included
    interior = [i + j * ny for j in range(1, nz - 1) for i in range(1, ny)]
    assert np.allclose(K[interior], L[interior], rtol=1e-12, atol=1e-12 * abs(L).max())
    # at a wall P1 interpolates to the wall value; under the free surface the half cell carries no
    # energy, so the top row's lateral coupling is half the FV one
    top = [i + (nz - 1) * ny for i in range(1, ny - 1)]
    assert np.allclose(K[top, [t + 1 for t in top]], 0.5 * L[top, [t + 1 for t in top]])


def test_stress_and_robin_sides_keep_the_finite_volume_route():
    problem, _ = heap_problem()
    assert unsupported(problem) is None
    from rheoflow.problem import Traction

    sides = dict(problem.velocity.boundaries, z_max=Traction(1.0))
    import dataclasses

    other = dataclasses.replace(problem, boundaries=sides)
    assert "stress" in unsupported(other)
