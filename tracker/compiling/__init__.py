"""Compiling: numba's ``njit`` with a cache kept fresh (:mod:`.jit`), which route a call takes while
the cache is cold and the background process that fills it (:mod:`.warm`), and the line said
while numba compiles (:mod:`.notice`). The ground floor beside :mod:`tracker.exceptions`,
:mod:`tracker.checks` and :mod:`tracker.files`: it imports nothing of tracker.
"""
