"""The array bundles compiled code takes as one argument (flightstack/bundle.py): a bundle is refused with
the field named when an array is missing, unknown, or not of the declared dtype, rank and layout;
a good one shares memory with the arrays it was made from (compiled writes are seen by numpy)."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.world import KERNEL_FIELDS, World, make_kernel, world_tick


def _arrays():
    return dict(World("single-rotor", seed=1).kernel_arrays)


def test_missing_or_unknown_fields_are_refused():
    a = _arrays()
    del a["fan_shape"]
    with pytest.raises(ValueError, match="fan_shape"):
        make_kernel(**a)
    a = _arrays()
    a["spare"] = np.zeros(3)
    with pytest.raises(ValueError, match="spare"):
        make_kernel(**a)


@pytest.mark.parametrize("bad", [np.zeros(17, dtype=np.float32), np.zeros((17, 1)), np.zeros(34)[::2]],
                         ids=["dtype", "rank", "layout"])  # fmt: skip
def test_an_array_of_the_wrong_kind_is_refused_by_name(bad):
    a = _arrays()
    a["x"] = bad
    with pytest.raises(TypeError, match="'x'"):
        make_kernel(**a)


def test_the_bundle_shares_the_arrays():
    w = World("single-rotor", seed=1)
    assert [f[0] for f in KERNEL_FIELDS] == list(w.kernel_arrays)
    clock = w.kernel_arrays["clock"]
    t = w.t_us
    world_tick(w.kernel, np.array([0.3]), t, np.zeros(1))
    assert clock[0] == t + 1000 and w.t_us == t + 1000


def test_the_kernel_keeps_its_arrays_alive():
    # its fields are unowned views (sitl/borrowed.py): a kernel made from temporaries must own them,
    # or compiled reads of it would see freed memory (a test's kernel of np.zeros read garbage once)
    import gc
    import weakref

    a = _arrays()
    clock = weakref.ref(a["clock"])
    k = make_kernel(**a)
    del a
    gc.collect()
    assert clock() is not None
    del k
    gc.collect()
    assert clock() is None
