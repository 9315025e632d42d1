"""The 2-D finite-volume operator on its own: a manufactured solution of a nonlinear law, and its
Jacobian against finite differences (the cross terms of the anisotropic flux included)."""
import numpy as np
import pytest
from pydantic import BaseModel
from scipy.sparse.linalg import spsolve

from rheoflow.geometry.base import Axis, Boundary, Problem
from rheoflow.rheology.base import Rheology
from rheoflow.schema import Material


class _NoParams(BaseModel):
    pass


class ShearThickening(Rheology):
    """eta = 1 + |g|^2: smooth and strongly nonlinear, so the tangential gradient matters in |g|."""

    Params = _NoParams
    needs_regularization = False

    def viscosity(self, shear_rate, pressure):
        return 1.0 + np.asarray(shear_rate) ** 2 + 0 * np.asarray(pressure)

    def viscosity_derivative(self, shear_rate, pressure):
        return 2.0 * np.asarray(shear_rate) + 0 * np.asarray(pressure)

    def yield_stress(self, pressure):
        return np.zeros(np.shape(pressure))


LAW = ShearThickening(_NoParams(), Material())


def exact(y, z):  # zero on y = 0, 1 and z = 0; du/dz = 0 on z = 1
    return np.sin(np.pi * y) * np.sin(np.pi * z / 2)


def flux(y, z):
    gy = np.pi * np.cos(np.pi * y) * np.sin(np.pi * z / 2)
    gz = np.pi / 2 * np.sin(np.pi * y) * np.cos(np.pi * z / 2)
    eta = 1 + gy**2 + gz**2
    return eta * gy, eta * gz


def divergence(y, z, h=1e-5):  # of the exact flux, by central differences (error ~1e-10)
    return ((flux(y + h, z)[0] - flux(y - h, z)[0]) + (flux(y, z + h)[1] - flux(y, z - h)[1])) / (2 * h)


def discretization(n, graded):
    from rheoflow.solvers.operators import Discretization

    z_faces = 1 - np.linspace(1, 0, n + 1) ** 1.5 if graded else np.linspace(0, 1, n + 1)
    problem = Problem(axes=(Axis.uniform("y", 1.0, n), Axis("z", z_faces)),
                      boundaries={"y_min": Boundary.wall(), "y_max": Boundary.wall(),
                                  "z_min": Boundary.wall(), "z_max": Boundary.free()},
                      pressure=lambda x: np.ones_like(x["z"]), body_force=0.0, rheology=LAW, material=Material())
    return Discretization.build(problem)


@pytest.mark.parametrize("graded", [False, True])
def test_manufactured_nonlinear_solution_converges_at_second_order(graded):
    errors = []
    for n in (8, 16, 32, 64):
        d = discretization(n, graded)
        y, z = d.mesh.cellCenters.value
        source = -divergence(y, z) * d.volumes
        u = np.zeros(len(d.volumes))
        for _ in range(30):
            R, J = d.residual_and_jacobian(u, LAW)
            du = spsolve(J, -(R + source))
            u += du
            if np.linalg.norm(du) < 1e-12:
                break
        errors.append(np.sqrt(np.sum((u - exact(y, z)) ** 2 * d.volumes)))
    rates = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all(rates > 1.95), rates


def test_jacobian_matches_finite_differences_with_cross_terms():
    d = discretization(6, graded=True)
    u = np.random.default_rng(1).random(len(d.volumes))
    _, J = d.residual_and_jacobian(u, LAW)
    h = 1e-6
    fd = np.column_stack([(d.residual(u + h * e, LAW) - d.residual(u - h * e, LAW)) / (2 * h)
                          for e in np.eye(len(u))])
    assert np.abs(J.toarray() - fd).max() < 1e-6 * np.abs(fd).max()
    # the tangential gradient couples diagonal neighbours: a 9-point stencil in the interior
    assert max(np.diff(J.tocsr().indptr)) == 9


@pytest.mark.parametrize("faces", [[np.linspace(0.0, 2.0, 21)], [np.linspace(0.0, 1.0, 9), np.linspace(-0.5, 0.3, 7)]])
def test_uniform_axes_get_fipys_uniform_grid_with_the_same_geometry(faces):
    """The closed-form geometry of FiPy's uniform grid equals that of the non-uniform grid of the same
    widths; a graded axis keeps the non-uniform one."""
    import fipy

    from rheoflow.solvers._fipy import mesh_for

    axes = [Axis(name, f) for name, f in zip("yz", faces)]
    mesh = mesh_for(axes)
    assert type(mesh).__name__.startswith("Uniform")
    widths = {"dx": axes[0].widths} if len(axes) == 1 else {"dx": axes[0].widths, "dy": axes[1].widths}
    general = (fipy.Grid1D if len(axes) == 1 else fipy.Grid2D)(**widths) + [[a.faces[0]] for a in axes]
    assert not type(general).__name__.startswith("Uniform")
    for name in ("cellCenters", "faceCenters", "faceNormals", "cellVolumes", "_faceAreas", "_cellDistances"):
        a, b = (np.asarray(getattr(m, name).value if hasattr(getattr(m, name), "value") else getattr(m, name))
                for m in (mesh, general))
        assert np.allclose(a, b, rtol=1e-12, atol=1e-14), name
    assert np.array_equal(np.ma.filled(mesh.faceCellIDs, -1), np.ma.filled(general.faceCellIDs, -1))
    graded = [Axis("z", np.array([0.0, 0.1, 0.3, 0.6]))]
    assert not type(mesh_for(graded)).__name__.startswith("Uniform")
