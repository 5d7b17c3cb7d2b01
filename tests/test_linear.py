"""bicycle.linear against Meijaard et al. (2007): matrices, Table 2 eigenvalues, critical speeds."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from support.meijaard_closed_form import canonical_matrices as closed_form

from bicycle import BenchmarkParameters
from bicycle.parameters import InertiaWarning
from bicycle.linear import canonical_matrices, capsize_speed, eigenvalues, state_space, weave_speed

NAMES = ("M", "C1", "K0", "K2")


@pytest.fixture(scope="module")
def benchmark() -> BenchmarkParameters:
    return BenchmarkParameters.benchmark()


def test_published_parameters_are_the_benchmark(meijaard2007):
    assert BenchmarkParameters.from_dict(meijaard2007["parameters"]) == BenchmarkParameters.benchmark()


@pytest.mark.parametrize("index", range(4), ids=NAMES)
def test_canonical_matrices_match_published(benchmark, meijaard2007, index):
    computed = canonical_matrices(benchmark)[index]
    published = np.array(meijaard2007["canonical_matrices"][NAMES[index]])
    nonzero = published != 0.0
    rel = np.abs(computed[nonzero] - published[nonzero]) / np.abs(published[nonzero])
    assert rel.max() < 1e-10
    # published zeros: zero up to rounding of the entries' scale
    assert np.all(np.abs(computed[~nonzero]) < 1e-12 * np.abs(published).max())


def test_closed_form_reproduces_published(benchmark, meijaard2007):
    """The appendix formulas (as transcribed in tests/) give the published matrices."""
    for name, matrix in zip(NAMES, closed_form(benchmark.to_dict())):
        published = np.array(meijaard2007["canonical_matrices"][name])
        np.testing.assert_allclose(matrix, published, rtol=1e-12, atol=1e-12)


def _random_bicycle(rng: np.random.Generator) -> BenchmarkParameters:
    """A benchmark-like bicycle with every parameter perturbed (still physical)."""
    base = BenchmarkParameters.benchmark().to_dict()
    for _ in range(100):
        values = {k: v * rng.uniform(0.7, 1.3) for k, v in base.items()}
        values["g"] = base["g"]
        try:
            with warnings.catch_warnings():  # physical: no triangle inequality missed
                warnings.simplefilter("error", InertiaWarning)
                return BenchmarkParameters(**values)
        except (ValueError, InertiaWarning):
            continue
    raise AssertionError("no valid random bicycle")


@pytest.mark.parametrize("seed", range(5))
def test_linearization_matches_closed_form_for_other_bicycles(seed):
    params = _random_bicycle(np.random.default_rng(seed))
    for name, ours, theirs in zip(NAMES, canonical_matrices(params), closed_form(params.to_dict())):
        scale = np.abs(theirs).max()
        np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12 * scale, err_msg=name)


def test_mass_matrix_symmetric_positive_definite(benchmark):
    mass = canonical_matrices(benchmark)[0]
    assert np.allclose(mass, mass.T, rtol=0, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(mass) > 0)


def test_zero_speed_eigenvalues(benchmark):
    """Table 2 note: at v = 0 the roots are +-3.13164324790656 and +-5.53094371765393."""
    ev = np.sort(eigenvalues(benchmark, 0.0).real)
    np.testing.assert_allclose(ev, [-5.53094371765393, -3.13164324790656,
                                    3.13164324790656, 5.53094371765393], rtol=0, atol=1e-10)


@pytest.mark.parametrize("row", range(10))
def test_table2_eigenvalues(benchmark, meijaard2007, row):
    v, weave_re, weave_im, capsize, castering = meijaard2007["eigenvalues_table_2"]["rows"][row]
    ev = eigenvalues(benchmark, v)
    complex_pair = ev[np.abs(ev.imag) > 1e-9]
    real = np.sort(ev[np.abs(ev.imag) <= 1e-9].real)
    assert complex_pair.size == 2
    assert abs(complex_pair[0].real - weave_re) < 1e-10
    assert abs(abs(complex_pair[0].imag) - weave_im) < 1e-10
    assert abs(real[-1] - capsize) < 1e-10
    assert abs(real[0] - castering) < 1e-10


def test_weave_speed(benchmark, meijaard2007):
    assert abs(weave_speed(benchmark) - meijaard2007["characteristic_speeds"]["weave_speed"]) < 1e-9


def test_capsize_speed(benchmark, meijaard2007):
    assert abs(capsize_speed(benchmark) - meijaard2007["characteristic_speeds"]["capsize_speed"]) < 1e-9


def test_weave_frequency_at_weave_speed(benchmark, meijaard2007):
    ref = meijaard2007["characteristic_speeds"]
    ev = eigenvalues(benchmark, ref["weave_speed"])
    assert abs(np.abs(ev.imag).max() - ref["weave_frequency_at_weave_speed"]) < 1e-9


def test_state_space_matches_canonical_form(benchmark):
    a, b = state_space(benchmark, 5.0)
    mass, c1, k0, k2 = canonical_matrices(benchmark)
    # M q'' = f - v C1 q' - (g K0 + v^2 K2) q, column by column
    x = np.array([0.1, -0.2, 0.3, 0.05])
    f = np.array([1.5, -0.7])
    qdd = (a @ x + b @ f)[2:]
    residual = mass @ qdd + 5.0 * c1 @ x[2:] + (benchmark.g * k0 + 25.0 * k2) @ x[:2] - f
    assert np.abs(residual).max() < 1e-12


def test_no_gravity_still_linearizes(benchmark):
    """K0 is separated with g = 1 internally, so g = 0 gives the same matrices."""
    ref = canonical_matrices(benchmark)
    for ours, theirs in zip(canonical_matrices(benchmark.replace(g=0.0)), ref):
        np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-14)


def test_stable_range_lies_between_weave_and_capsize(benchmark):
    for v in (4.5, 5.0, 5.9):
        assert eigenvalues(benchmark, v).real.max() < 0
    for v in (4.0, 6.2):
        assert eigenvalues(benchmark, v).real.max() > 0
    assert math.isclose(weave_speed(benchmark), 4.29238253634111, abs_tol=1e-9)
