"""Compiled numerical kernels of :mod:`postproc` (private), one module per domain.

======================  ======================================================
module                  kernels for
======================  ======================================================
:mod:`.tach`            trigger, sub-sample edges, interval test, speed fit
:mod:`.sync`            the default synchronous estimator's angle fit and fit
:mod:`.spectra`         the spectrum's finishing pass, Hann peak interpolation,
                        the full spectrum ``|X ± iY|``, its whirl-peak search,
                        the noise-floor medians
:mod:`.block`           probe conversion with the window sums, windowing of
                        a block, the digital-tach level test
:mod:`.linalg`          small Cholesky solves and Chebyshev fits (shared)
:mod:`._twins`          the plain-Python/NumPy twin of every kernel (tests only)
======================  ======================================================

Rules for every kernel module
-----------------------------
* Every kernel is ``@njit(cache=True)``: the compile cost (about a second
  per module) is paid once per machine; later processes load the cache.
* Inputs are NumPy arrays of float64, float32 (sample blocks as stored, the
  float32 least-squares design and spectra), complex64/complex128 or int64,
  and scalars -- no Python objects, no optional arguments, no exceptions
  raised inside a kernel; the calling module validates its input first.
* Results go into caller-owned output arrays or are returned as arrays and
  scalar tuples.  Some kernels use ``fastmath`` flags to let sums vectorise;
  where NaN must still propagate (NaN checks by a sum), only
  ``reassoc``/``contract`` are allowed, never ``nnan``/``ninf``.
* A loop vectorises only when it runs from 0 over contiguous 1-D arrays:
  slice rows and ranges first (``r = x[c, a:b]`` then ``r[s]``).  An index
  with an offset (``x[c, a + s]``, ``for s in range(a, b)``) is wrapped when
  negative and that test keeps the loop scalar; a 2-D view of a window of a
  block is not contiguous (pass its rows, which are).  Floating-point
  min/max reductions do not vectorise even with ``fastmath`` (NumPy's do).
* Kernel modules import NumPy, numba and ``math`` only -- nothing of
  :mod:`postproc` above them -- so they form the lowest layer.
* Every public kernel (no leading underscore) has a twin registered in
  :data:`postproc._kernels._twins.TWINS`; ``tests/postproc/test_kernels.py``
  fails for a kernel without one and compares each pair.  Production code
  never calls a twin.
* A kernel exists because profiling showed the NumPy version costs a
  noticeable share of a window's time (``benchmarks/bench_pipeline.py``
  prints the breakdown of the batch).
"""
