"""sitl.borrowed: the world kernel's arrays as views without a reference count, owned by Python."""

from __future__ import annotations

import gc
import weakref

import numpy as np
from numba import njit

from sitl.borrowed import borrowed
from sitl.world import QUAD_HOVER_POINT, World, run_ticks


@njit(cache=True)
def _write_through(a, value):
    v = borrowed(a)
    v[1] = value
    return v


def test_a_borrowed_view_is_the_array_itself():
    a = np.zeros(3)
    out = _write_through(a, 2.5)
    assert out is a  # boxed back to the numpy object it views (its parent), not a copy
    np.testing.assert_array_equal(a, [0.0, 2.5, 0.0])


def _flown(world_kept: bool) -> np.ndarray:
    w = World("quad", seed=5)
    w.place(QUAD_HOVER_POINT, 1350.0)
    k = w.kernel
    x = w.plant.x
    if not world_kept:
        del w
        gc.collect()  # only the kernel (its proxy owns the arrays) is left
    run_ticks(k, np.full(4, 0.535), 100_000, 200, np.zeros(4))
    return x.copy()


def test_the_kernel_keeps_its_arrays_without_the_world():
    kept, dropped = _flown(True), _flown(False)
    assert abs(kept[2] - QUAD_HOVER_POINT[2]) > 1e-6  # it moved in the 200 ticks
    np.testing.assert_array_equal(kept, dropped)


def test_the_kernel_owns_its_arrays_and_frees_them_with_it():
    w = World("quad", seed=5)
    state = weakref.ref(w.plant.x)
    k = w.kernel
    del w
    gc.collect()
    assert state() is not None  # the kernel alone keeps the arrays its views point into
    del k
    gc.collect()
    assert state() is None  # and they go with it: no leak
