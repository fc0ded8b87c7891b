"""Time spherical harmonic transforms: ms per analysis + synthesis vs lmax, one thread.

Grids, each the one a solver of degree L uses:

* ``F1``: the py-pde grid of SphereSurfaceGrid (the state), nlat = L + 2,
  nphi = 2 L + 2. SHTns cannot do it: its analysis on the regular grid is a quadrature
  that needs nlat > 2 L (measured: round-trip error 0.3 at L = 63 without the guard).
  Its synthesis alone works there, timed in a second table against ducc0's;
* ``GL 3/2``: Gauss-Legendre grid that dealiases quadratic products,
  ``make_dealiasing_sht(L, 2)`` (coefficients to L; dealias "3/2");
* ``GL 2x``: the grid that dealiases cubic products, ``make_dealiasing_sht(L, 3)``
  (coefficients to L);
* ``GL 2x/2L``: the degree-2L transform the dealias "2" solver runs on that grid
  (``make_sht(2 L, nlat=..., nphi=..., geometry="GL")``).

For every grid and lmax the two backends (ducc0 always, shtns when importable) are
timed back to back, so their ratio is measured under the same load. Each row also says
which backend :func:`make_sht` / :func:`make_dealiasing_sht` pick on their own ("auto")
and checks the shtns transforms against ducc0's: the largest difference of a synthesis
(relative to the largest grid value), of an analysis of that grid function (relative to
the largest coefficient), and whether two shtns runs on the same input are bitwise equal.
A last table times SHTns on the dealiasing grids (all have an odd nlat) against the same
grids with one ring more.

It also times py-pde's registered ``laplace`` operator on SphereSurfaceGrid (numpy
backend, including the ghost-cell copy) to show the overhead over the bare transforms.

Run: ``python benchmarks/sht_transforms.py [--lmax 63 127 255 511] [--repeat 5]``
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import sys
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


def random_alm(sht, rng: np.random.Generator) -> np.ndarray:
    """Random coefficients of a real field band-limited to ``sht.lmax``."""
    alm = rng.standard_normal(sht.nalm) + 1j * rng.standard_normal(sht.nalm)
    alm[sht.m == 0] = alm[sht.m == 0].real
    return alm


def time_transform_pair(sht, repeat: int, rng: np.random.Generator) -> float:
    """ms per analysis + synthesis of a random band-limited field."""
    f = sht.synthesis(random_alm(sht, rng))
    out_alm = sht.zeros()
    out_f = np.empty(sht.shape)

    def pair():
        sht.analysis(f, out=out_alm)
        sht.synthesis(out_alm, out=out_f)

    return _time_ms(pair, repeat)


def compare_backends(ref, other, rng: np.random.Generator) -> tuple[float, float, bool]:
    """Relative max differences of `other` against `ref` and bitwise repeatability.

    Returns (synthesis difference / max |f|, analysis difference / max |alm|, whether
    two syntheses and two analyses by `other` of the same input are bitwise equal).
    """
    alm = random_alm(ref, rng)
    f_ref, f_other = ref.synthesis(alm), other.synthesis(alm)
    d_syn = np.abs(f_other - f_ref).max() / np.abs(f_ref).max()
    a_ref, a_other = ref.analysis(f_ref), other.analysis(f_ref)
    d_ana = np.abs(a_other - a_ref).max() / np.abs(a_ref).max()
    same = np.array_equal(other.synthesis(alm), f_other) and np.array_equal(
        other.analysis(f_ref), a_other
    )
    return float(d_syn), float(d_ana), bool(same)


def time_laplace_operator(lmax: int, repeat: int, rng: np.random.Generator) -> float:
    """ms per call of the registered py-pde laplace operator (numpy backend)."""
    from gsh_pypde.grids import SphereSurfaceGrid

    grid = SphereSurfaceGrid(1.0, lmax, backend="ducc0")
    op = grid.make_operator_no_bc("laplace", backend="numpy")
    full = np.zeros(grid._shape_full)
    full[1:-1, 1:-1] = grid.sht.synthesis(grid.sht.analysis(rng.standard_normal(grid.shape)))
    out = np.empty(grid.shape)
    return _time_ms(lambda: op(full, out), repeat)


def _grid_factories():
    """name -> factory(L, backend) of the transforms a degree-L solver uses."""
    from gsh_pypde.grids import make_dealiasing_sht, make_sht

    def fine2(L, be):
        g = make_dealiasing_sht(L, 3, backend="ducc0")
        return make_sht(2 * L, nlat=g.nlat, nphi=g.nphi, geometry="GL", backend=be)

    return {
        "F1": lambda L, be: make_sht(L, backend=be),
        "GL 3/2": lambda L, be: make_dealiasing_sht(L, 2, backend=be),
        "GL 2x": lambda L, be: make_dealiasing_sht(L, 3, backend=be),
        "GL 2x/2L": fine2,
    }


def _pair_table(args, backends, rng) -> None:
    """The main table: both backends back to back on every solver grid."""
    have_shtns = "shtns" in backends
    header = (
        f"{'grid':8s} {'lmax':>4s} {'nlat x nphi':>11s} {'ducc0':>8s} {'shtns':>8s} "
        f"{'ratio':>6s} {'auto':>6s} {'fastest':>7s} {'d_syn':>8s} {'d_ana':>8s} {'det':>4s}"
    )
    print(header)
    print("-" * len(header))
    for name, factory in _grid_factories().items():
        for L in args.lmax:
            ref = factory(L, "ducc0")
            t = {"ducc0": time_transform_pair(ref, args.repeat, rng)}
            other = None
            if have_shtns:
                try:
                    other = factory(L, "shtns")
                except ValueError:
                    pass  # shtns cannot do it (the F1 state grid)
            if other is not None:
                t["shtns"] = time_transform_pair(other, args.repeat, rng)
            auto = factory(L, None).backend
            fastest = min(t, key=t.get)
            cells = [f"{name:8s}", f"{L:4d}", f"{ref.nlat}x{ref.nphi}".rjust(11)]
            cells.append(f"{t['ducc0']:8.3f}")
            if other is None:
                cells += [f"{'n/a':>8s}", f"{'':>6s}"]
                diffs = f"{'':>8s} {'':>8s} {'':>4s}"
            else:
                d_syn, d_ana, det = compare_backends(ref, other, rng)
                cells += [f"{t['shtns']:8.3f}", f"{t['ducc0'] / t['shtns']:6.2f}"]
                diffs = f"{d_syn:8.1e} {d_ana:8.1e} {'yes' if det else 'NO':>4s}"
            cells += [f"{auto:>6s}", f"{fastest:>7s}", diffs]
            print(" ".join(cells))
    print(
        "\nratio = ducc0 / shtns time; auto = backend picked when none is requested;"
        "\nd_syn, d_ana = max |shtns - ducc0| / max |ducc0| of a synthesis and an analysis;"
        "\ndet = two shtns runs on the same input are bitwise equal"
    )


@contextlib.contextmanager
def _quiet_fd(fd: int):
    """Silence the C-level output of file descriptor `fd` (SHTns prints warnings there)."""
    sys.stdout.flush()
    saved = os.dup(fd)
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), fd)
    try:
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def _f1_synthesis_table(args, rng) -> None:
    """Synthesis alone on the F1 state grid: ducc0 against raw SHTns (no analysis)."""
    import shtns

    from gsh_pypde.grids import make_sht

    print("\nF1 state grid, synthesis alone (ms; shtns's analysis is wrong on this grid):")
    header = f"{'lmax':>4s} {'ducc0':>8s} {'shtns':>8s} {'ratio':>6s} {'d_syn':>8s}"
    print(header)
    print("-" * len(header))
    for L in args.lmax:
        ref = make_sht(L, backend="ducc0")
        sh = shtns.sht(L, L, norm=shtns.sht_orthonormal, nthreads=1)
        with _quiet_fd(1), _quiet_fd(2):  # its warning that analysis needs nlat > 2 L
            sh.set_grid(
                nlat=ref.nlat,
                nphi=ref.nphi,
                flags=shtns.sht_reg_fast | shtns.SHT_PHI_CONTIGUOUS,
                polar_opt=0.0,
            )
        alm = random_alm(ref, rng)
        f_ref, f_sh = ref.synthesis(alm), np.empty(ref.shape)
        sh.SH_to_spat(alm, f_sh)
        d_syn = np.abs(f_sh - f_ref).max() / np.abs(f_ref).max()
        t_d = _time_ms(lambda ref=ref, alm=alm, f=f_ref: ref.synthesis(alm, out=f), args.repeat)
        t_s = _time_ms(lambda sh=sh, alm=alm, f=f_sh: sh.SH_to_spat(alm, f), args.repeat)
        print(f"{L:4d} {t_d:8.3f} {t_s:8.3f} {t_d / t_s:6.2f} {d_syn:8.1e}")


def _parity_table(args, rng) -> None:
    """SHTns on the dealiasing grids (odd nlat) against one ring more (even nlat).

    SHTns runs a slower kernel ("odd") when nlat is odd, which every grid of
    :func:`make_dealiasing_sht` is; an extra ring keeps the quadrature exact.
    """
    from gsh_pypde.grids import make_dealiasing_sht, make_sht

    print("\nshtns, dealiasing grid (odd nlat) against nlat + 1 (ms, best of interleaved runs):")
    header = f"{'grid':8s} {'lmax':>4s} {'nlat':>5s} {'shtns':>8s} {'nlat+1':>8s} {'gain':>6s}"
    print(header)
    print("-" * len(header))
    for name, order in (("GL 3/2", 2), ("GL 2x", 3)):
        for L in args.lmax:
            g = make_dealiasing_sht(L, order, backend="shtns")
            even = make_sht(L, nlat=g.nlat + 1, nphi=g.nphi, geometry="GL", backend="shtns")
            t_odd = t_even = math.inf
            for _ in range(3):  # interleaved, so that both see the same load
                t_odd = min(t_odd, time_transform_pair(g, args.repeat, rng))
                t_even = min(t_even, time_transform_pair(even, args.repeat, rng))
            print(f"{name:8s} {L:4d} {g.nlat:5d} {t_odd:8.3f} {t_even:8.3f} {t_odd / t_even:6.2f}")


def main(argv: list[str] | None = None) -> None:
    import ducc0

    from gsh_pypde.grids import available_backends

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lmax", type=int, nargs="+", default=[63, 127, 255, 511])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)

    backends = available_backends()  # imports shtns quietly when it is installed
    versions = [f"numpy {np.__version__}", f"ducc0 {ducc0.__version__}"]
    if "shtns" in backends:
        import shtns

        versions.append(f"shtns {getattr(shtns, '__version__', '?')}")
    print(f"machine : {platform.machine()}, {_cpu_name()}, {os.cpu_count()} logical CPUs")
    print(f"python  : {platform.python_version()}; " + ", ".join(versions))
    print("threads : 1 (nthreads=1, OMP_NUM_THREADS=1)")
    print("unit    : ms per analysis + synthesis (best of repeats)\n")

    _pair_table(args, backends, rng)
    if "shtns" in backends:
        _f1_synthesis_table(args, rng)
        _parity_table(args, rng)
    cells = [f"{time_laplace_operator(L, args.repeat, rng):.3f}" for L in args.lmax]
    print(f"\npy-pde laplace operator on F1 (ms; lmax {args.lmax}): " + ", ".join(cells))


if __name__ == "__main__":
    main()
