"""Time spherical harmonic transforms: ms per analysis + synthesis vs lmax, one thread.

For every available backend (ducc0 always, shtns when importable) and grid:

* ``F1``: the py-pde grid of SphereSurfaceGrid, nlat = lmax + 2, nphi = 2 lmax + 2
  (shtns cannot do it: its regular grid needs nlat > 2 lmax);
* ``GL 3/2``: Gauss-Legendre grid that dealiases quadratic products
  (``make_dealiasing_sht(lmax, 2)``);
* ``GL 2x``: Gauss-Legendre grid that dealiases cubic products (``order=3``).

It also times py-pde's registered ``laplace`` operator on SphereSurfaceGrid (numpy
backend, including the ghost-cell copy) to show the overhead over the bare transforms.

Run: ``python benchmarks/sht_transforms.py [--lmax 63 127 255 511] [--repeat 5]``
"""

from __future__ import annotations

import argparse
import os
import platform
import timeit

# one thread everywhere; must be set before numpy / OpenMP libraries are loaded
for _var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402  (after the thread settings above)


def _cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _time_ms(func, repeat: int) -> float:
    """Best of `repeat` timings of `func` in ms (auto-ranged number of calls)."""
    timer = timeit.Timer(func)
    number, _ = timer.autorange()
    number = max(1, number // 4)  # autorange aims at 0.2 s; 0.05 s per sample is enough
    return min(timer.repeat(repeat=repeat, number=number)) / number * 1e3


def time_transform_pair(sht, repeat: int, rng: np.random.Generator) -> float:
    """ms per analysis + synthesis of a random band-limited field."""
    alm = rng.standard_normal(sht.nalm) + 1j * rng.standard_normal(sht.nalm)
    alm[sht.m == 0] = alm[sht.m == 0].real
    f = sht.synthesis(alm)
    out_alm = sht.zeros()
    out_f = np.empty(sht.shape)

    def pair():
        sht.analysis(f, out=out_alm)
        sht.synthesis(out_alm, out=out_f)

    return _time_ms(pair, repeat)


def time_laplace_operator(lmax: int, repeat: int, rng: np.random.Generator) -> float:
    """ms per call of the registered py-pde laplace operator (numpy backend)."""
    from gsh_pypde.grids import SphereSurfaceGrid

    grid = SphereSurfaceGrid(1.0, lmax, backend="ducc0")
    op = grid.make_operator_no_bc("laplace", backend="numpy")
    full = np.zeros(grid._shape_full)
    full[1:-1, 1:-1] = grid.sht.synthesis(grid.sht.analysis(rng.standard_normal(grid.shape)))
    out = np.empty(grid.shape)
    return _time_ms(lambda: op(full, out), repeat)


def main(argv: list[str] | None = None) -> None:
    import ducc0

    from gsh_pypde.grids import available_backends, make_dealiasing_sht, make_sht

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lmax", type=int, nargs="+", default=[63, 127, 255, 511])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)

    backends = available_backends()
    versions = [f"numpy {np.__version__}", f"ducc0 {ducc0.__version__}"]
    if "shtns" in backends:
        import shtns

        versions.append(f"shtns {getattr(shtns, '__version__', '?')}")
    print(f"machine : {platform.machine()}, {_cpu_name()}, {os.cpu_count()} logical CPUs")
    print(f"python  : {platform.python_version()}; " + ", ".join(versions))
    print("threads : 1 (nthreads=1, OMP_NUM_THREADS=1)")
    print("unit    : ms per analysis + synthesis (best of repeats)\n")

    grids = {
        "F1": lambda L, be: make_sht(L, backend=be),
        "GL 3/2": lambda L, be: make_dealiasing_sht(L, 2, backend=be),
        "GL 2x": lambda L, be: make_dealiasing_sht(L, 3, backend=be),
    }
    header = f"{'backend':8s} {'grid':7s} " + " ".join(f"{f'lmax={L}':>9s}" for L in args.lmax)
    print(header)
    print("-" * len(header))
    for backend in backends:
        for name, factory in grids.items():
            cells = []
            for L in args.lmax:
                try:
                    sht = factory(L, backend)
                except ValueError:
                    cells.append("n/a")  # e.g. shtns cannot do the F1 grid nlat = lmax+2
                    continue
                cells.append(f"{time_transform_pair(sht, args.repeat, rng):.3f}")
            print(f"{backend:8s} {name:7s} " + " ".join(f"{c:>9s}" for c in cells))
    cells = [f"{time_laplace_operator(L, args.repeat, rng):.3f}" for L in args.lmax]
    print(f"{'py-pde':8s} {'laplace':7s} " + " ".join(f"{c:>9s}" for c in cells))
    print("\nGrid sizes (nlat x nphi):")
    for name, factory in grids.items():
        sizes = []
        for L in args.lmax:
            sht = factory(L, "ducc0")
            sizes.append(f"{sht.nlat}x{sht.nphi}")
        print(f"  {name:7s} " + "  ".join(sizes))


if __name__ == "__main__":
    main()
