"""glibc malloc settings that keep large freed buffers for the next request, set before spinning.

A 1 kHz plan of 10 s is about 1.2 MB per array (samples, CDR buffer, the ``bytes`` published).
glibc returns such blocks to the kernel when they are freed (``mmap``/``munmap`` above its
threshold, heap trimming below), so every request takes fresh pages again, and in a process with
threads on other CPUs each unmapping interrupts them to flush their TLBs: the node's CDR build and
its whole request then take noticeably longer. The entry points (:func:`~.node_main.spin_node`) and
the benchmarks therefore fix the thresholds:
blocks up to 16 MiB come from the heap, and up to 256 MiB of free heap is kept. The cost is that a
process's resident memory stays at its peak. A process of your own that embeds the nodes calls
:func:`keep_freed_memory` (or sets ``MALLOC_MMAP_THRESHOLD_`` and ``MALLOC_TRIM_THRESHOLD_``).
Elsewhere than glibc it does nothing.
"""

import ctypes
import ctypes.util

# mallopt parameters (malloc.h).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 16 * 2**20  # bytes: larger blocks are still mapped (and returned) one by one
TRIM_THRESHOLD = 256 * 2**20  # bytes of free heap top kept


def keep_freed_memory():
    """Set glibc's mmap and trim thresholds (module notes); return whether both were set.

    Returns
    -------
    bool
        False where the C library has no ``mallopt`` (not glibc) or refused a value.
    """
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(
        mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) and mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    )
