"""Chunked, optionally threaded loops over pixel or triangle ranges.

NumPy releases the GIL inside its kernels, so two threads working on disjoint chunks use both
cores. Each chunk writes only its own slice of preallocated outputs and the chunk boundaries do
not depend on the thread count, so the results are bit-for-bit identical for any ``threads``.
Chunks of ~64k elements also keep the temporaries of long NumPy expressions in cache.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np

__all__ = [
    "PRODUCT_ROWS",
    "THREADS_ENV",
    "for_chunks",
    "row_blocks",
    "row_product",
    "rows",
    "take_rows",
    "thread_count",
]

CHUNK = 1 << 16
#: Rows per block of :func:`row_product` (and of the shadow lookup's per-point work): OpenBLAS
#: runs a (M, 3) x (3, 4) product on its own threads from M ~ 20k on, and waking them costs far
#: more than the product (measured on a loaded 2-core machine: 50k x 3 by 3 x 4, 9.6 ms threaded,
#: 0.23 ms in 16k-row blocks); the blocks also keep (M, 3) temporaries in the L2 cache.
PRODUCT_ROWS = 8192
#: The environment variable that sets what ``threads=0`` means (a positive integer), like
#: ``OMP_NUM_THREADS``: the distributed report sets it to cores // workers in each worker process.
THREADS_ENV = "LOCALILLUM_THREADS"


def thread_count(requested: int) -> int:
    """``requested`` threads; when 0, ``$LOCALILLUM_THREADS`` if it is a positive integer, else one
    per available core."""
    if requested > 0:
        return requested
    value = os.environ.get(THREADS_ENV, "").strip()
    if value.isdigit() and int(value) > 0:
        return int(value)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@lru_cache(maxsize=4)
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="localillum")


def for_chunks(count: int, work: Callable[[slice], None], threads: int, chunk: int = CHUNK) -> None:
    """Call ``work(slice)`` for consecutive slices covering range(count)."""
    slices = [slice(start, min(count, start + chunk)) for start in range(0, count, chunk)]
    workers = min(thread_count(threads), len(slices))
    if workers <= 1:
        for piece in slices:
            work(piece)
        return
    for future in [_pool(workers).submit(work, piece) for piece in slices]:
        future.result()


def rows(array: np.ndarray) -> np.ndarray:
    """(N,) view of a C-contiguous (N, ...) array with one opaque item per row.

    NumPy's fancy indexing moves a whole (3,) float row as one item this way, 2-3x faster than
    indexing the (N, 3) array (which loops over the trailing axis per row)."""
    if not array.flags.c_contiguous:
        raise ValueError("rows: expected a C-contiguous array")
    row_items = int(np.prod(array.shape[1:], dtype=np.int64))  # not size // rows: a table may be empty
    row_bytes = array.dtype.itemsize * row_items
    return (
        array.reshape(array.shape[0], row_items).view(np.dtype((np.void, row_bytes))).reshape(array.shape[0])
    )


def take_rows(table: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``table[index]`` for a C-contiguous (M, ...) table and an integer index array of any
    shape: shape index.shape + table.shape[1:], same dtype, bit-identical, faster."""
    table = np.ascontiguousarray(table)
    picked = np.take(rows(table), index)
    return picked.view(table.dtype).reshape(*index.shape, *table.shape[1:])


def row_blocks(start: int, end: int, size: int = PRODUCT_ROWS) -> list[slice]:
    """Consecutive slices of at most about ``size`` rows covering range(start, end), none of one
    row unless the range is one row: NumPy multiplies a single (1, k) row by another path (a
    matrix-vector product, rounded differently), any block of two rows or more exactly as the
    whole array (each output element is the same dot product, in the same order)."""
    bounds = [*range(start, end, size), end]
    if len(bounds) > 2 and bounds[-1] - bounds[-2] == 1:
        del bounds[-2]
    return [slice(a, b) for a, b in itertools.pairwise(bounds)]


def row_product(a: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``a @ matrix`` for an (M, k) ``a`` and a (k, m) ``matrix``, in :func:`row_blocks`:
    bit-identical to the single product, with BLAS kept on the calling thread."""
    out = np.empty((a.shape[0], matrix.shape[1]), dtype=np.result_type(a, matrix))
    for part in row_blocks(0, a.shape[0]):
        np.matmul(a[part], matrix, out=out[part])
    return out
