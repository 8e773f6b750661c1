"""A damaged file in numba's cache is a miss, removed with a notice, not a failed run."""

from __future__ import annotations

import logging

from numba.core.caching import IndexDataCacheFile

import cosim  # noqa: F401 - installs the guard (cosim.numba_cache.guard_numba_cache)


def test_a_garbage_index_or_data_file_is_a_miss_and_is_removed(tmp_path, caplog):
    caplog.set_level(logging.INFO, logger="cosim")
    cache = IndexDataCacheFile(str(tmp_path), "kernel-1.py311", source_stamp=(1.0, 10))
    cache.save("key", ("machine code",))
    assert cache.load("key") == ("machine code",)
    data = next(tmp_path.glob("*.nbc"))
    data.write_bytes(b"\xbf garbage")                 # the data file: not a pickle
    assert cache.load("key") is None
    assert not data.exists() and "is damaged (UnpicklingError)" in caplog.text
    index = next(tmp_path.glob("*.nbi"))
    index.write_text("garbage\n")                     # the index file
    assert cache.load("key") is None
    assert not index.exists()
    cache.save("key", ("compiled again",))            # and the cache works again
    assert cache.load("key") == ("compiled again",)
