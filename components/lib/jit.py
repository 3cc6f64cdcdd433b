"""The compiled-kernel decorator shared by the pure cores (the fusion kernel, the depth caster)."""

from __future__ import annotations

from collections.abc import Callable

import numba

#: contract: FMAs only, no reassociation and no inf/nan shortcuts (results stay IEEE-exact enough to test)
OPTIONS = dict(nogil=True, fastmath={"contract"})


def jit_cached(fn: Callable | None = None, *, signature: object = None, **options: object) -> Callable:
    """numba.njit with the disk cache, or without it where numba finds no writable cache folder (it
    raises at decoration then): an installed read-only tree still runs. Usable bare or with options."""
    def wrap(f: Callable) -> Callable:
        args = (signature,) if signature else ()
        try:
            return numba.njit(*args, cache=True, **OPTIONS, **options)(f)
        except RuntimeError:
            return numba.njit(*args, cache=False, **OPTIONS, **options)(f)
    return wrap if fn is None else wrap(fn)
