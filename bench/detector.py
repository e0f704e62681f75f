"""detect() on a million multibeam soundings, and its plane grid against Open3D's, in one run.

    .venv/bin/python bench/detector.py [--runs 5] [--iterations 40]

The cloud is the paper's survey scaled up (sim_frontseat/clouds.py): lanes 70 m apart flown
at 10 m over a seabed 45 m deep with two hills, one lane skipped, 256 beams over 120 degrees
at 2 Hz and 1.5 m/s, 5 cm range noise, the 14 x 12 x 3 m wreck and a 2 m cylinder, thinned
to exactly 1,000,000 soundings. Prints detect's time per stage (the first, cold run and the
median of the others) and its throughput, then the same grid of planes fitted cell by cell
with Open3D's segment_plane (same cells, same soundings, same inlier threshold, as many
hypotheses as detect's first round): the time ratio, and the planes' error against the true
seabed at every seabed sounding. Open3D is imported here only.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from services.detector import detect  # noqa: E402
from services.detector.planes import (  # noqa: E402
    HYPOTHESES,
    INLIER_SIGMAS,
    MIN_FIT_POINTS,
    MIN_INLIER_M,
    Grid,
    bin_soundings,
)
from sim_frontseat.clouds import (  # noqa: E402
    BoxTarget,
    CylinderTarget,
    Hill,
    Lawnmower,
    RectHole,
    Seabed,
    survey,
)

N = 1_000_000
CELL = 5.0


def make_cloud(seed: int):
    plan = Lawnmower(n0=0.0, n1=410.0, e0=0.0, e1=490.0, lanes_e=tuple(range(0, 491, 70)),
                  skip_lanes=(3,), depth_m=10.0, beams=256, rate_hz=2.0, noise_m=0.05)
    bed = Seabed(depth=45.0, slope=(0.005, -0.003), roughness=0.0, hills=[
        Hill(center=(150.0, 250.0), height=5.0, sigma=40.0),
        Hill(center=(300.0, 80.0), height=-3.0, sigma=30.0),
    ])
    targets = [
        BoxTarget(kind="box", center=(120.0, 180.0), size=(14.0, 12.0, 3.0), yaw=30.0),
        CylinderTarget(kind="cylinder", center=(60.0, 40.0), radius=1.0, height=2.0),
    ]
    cloud = survey(plan, bed, targets, holes=[RectHole(250.0, 380.0, 300.0, 420.0)], spikes=1e-4,
                   seed=seed)
    if len(cloud.soundings) < N:
        raise SystemExit(f"the survey made only {len(cloud.soundings)} soundings")
    keep = np.sort(np.random.default_rng(seed).choice(len(cloud.soundings), N, replace=False))
    cloud.soundings = cloud.soundings[keep]  # thinned evenly, still in ping order
    return cloud


def open3d_planes(soundings: np.ndarray, area: np.ndarray, tau_m: float, iterations: int):
    """Planes (cells, 3) fitted cell by cell with segment_plane, NaN where it gave none."""
    import open3d as o3d

    grid = Grid.covering(area.min(axis=0), area.max(axis=0), CELL)
    b = bin_soundings(grid, soundings)
    cells = np.flatnonzero(b.counts >= MIN_FIT_POINTS)
    local = np.column_stack([b.dn_m, b.de_m, b.depth_m]).astype(np.float64)
    # Depths relative to each cell's mean, as detect's are to its plane: keeps d small.
    planes = np.full((grid.size, 3), np.nan)
    o3d.utility.random.seed(0)
    t0 = time.perf_counter()
    for c in cells:
        pts = local[b.starts[c]: b.starts[c] + b.counts[c]]
        z0 = pts[:, 2].mean()
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts - [0.0, 0.0, z0]))
        (a, bb, cz, d), _ = pcd.segment_plane(tau_m, 3, iterations)
        if abs(cz) > 1e-6:
            planes[c] = [z0 - d / cz, -a / cz, -bb / cz]
    return planes, time.perf_counter() - t0, grid, b, cells


def plane_errors(planes: np.ndarray, grid: Grid, b, cloud, cells: np.ndarray):
    """Error of each cell's plane against the true seabed at the cell's seabed soundings, the
    error at each cell's centre, and the cell of each error."""
    cn, ce = grid.centres()
    n = b.dn_m.astype(np.float64) + np.repeat(cn.ravel(), b.counts)
    e = b.de_m.astype(np.float64) + np.repeat(ce.ravel(), b.counts)
    truth = cloud.seabed.depth_at(n, e)
    on_seabed = np.abs(b.depth_m - truth) < 0.25  # not a target's top or wall, not a spike
    take = np.zeros(grid.size, dtype=bool)
    take[cells] = True
    use = on_seabed & np.repeat(take, b.counts)
    p = planes[b.cell[use]]
    err = p[:, 0] + p[:, 1] * b.dn_m[use] + p[:, 2] * b.de_m[use] - truth[use]
    centre_err = planes[cells, 0] - cloud.seabed.depth_at(cn.ravel()[cells], ce.ravel()[cells])
    return err, centre_err, b.cell[use]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="timed runs after the first")
    ap.add_argument("--iterations", type=int, nargs="+", default=[HYPOTHESES, 10 * HYPOTHESES],
                    help="segment_plane's RANSAC iterations per cell, one row each")
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()

    t0 = time.perf_counter()
    cloud = make_cloud(args.seed)
    area = np.asarray(cloud.area)
    print(f"cloud: {len(cloud.soundings):,} soundings over {np.ptp(area[:, 0]):.0f} x "
          f"{np.ptp(area[:, 1]):.0f} m, made in {time.perf_counter() - t0:.1f} s")

    cold = detect(cloud.soundings, cloud.area, cell=CELL)
    runs = [detect(cloud.soundings, cloud.area, cell=CELL) for _ in range(args.runs)]
    result = runs[-1]
    stages = list(cold.timings)
    print(f"\ndetect(): {result.soundings:,} soundings in the grid, noise {result.noise_m:.3f} m,"
          f" {len(result.targets)} targets, {len(result.gaps)} gaps")
    print(f"  {'stage':<12}{'cold ms':>10}{'median ms':>12}")
    median = {s: statistics.median(r.timings[s] for r in runs) for s in stages}
    for s in stages:
        print(f"  {s:<12}{1e3 * cold.timings[s]:>10.1f}{1e3 * median[s]:>12.1f}")
    rate = N / median["total"]
    print(f"  throughput  {rate / 1e6:.2f} M soundings/s (median; cold "
          f"{N / cold.timings['total'] / 1e6:.2f}); goal >= 2 M/s: "
          f"{'met' if rate >= 2e6 else 'NOT met'}")
    for t in result.targets:
        print(f"  target {t.id}: centre ({t.center[0]:.2f}, {t.center[1]:.2f}) size "
              f"{t.size[0]:.2f} x {t.size[1]:.2f} x {t.size[2]:.2f} m, yaw {t.yaw:.1f} deg, "
              f"top {t.top_depth:.2f} m, {t.points} soundings")
    for t in cloud.targets:
        print(f"  truth:    centre ({t.center[0]:.2f}, {t.center[1]:.2f}) size "
              f"{t.length:.2f} x {t.width:.2f} x {t.height:.2f} m, yaw {t.yaw_deg:.1f} deg, "
              f"top {t.top_depth:.2f} m")

    # The same cells and soundings for both; the threshold is two of detect's median noise.
    tau = float(np.clip(INLIER_SIGMAS * result.noise_m, MIN_INLIER_M, 0.25))
    det_s = median["store"] + median["own_fit"] + median["neighbours"]
    rows = [("detect", det_s, result.bathymetry.planes.reshape(-1, 3))]
    for it in args.iterations:
        flat, secs, grid, b, cells = open3d_planes(cloud.soundings, area, tau, it)
        rows.append((f"open3d {it}", median["store"] + secs, flat))
    print(f"\nplanes on {len(cells):,} cells of {CELL:g} m with 10+ soundings, inlier threshold "
          f"{tau:.3f} m; detect's planes\nfrom its store+own_fit+neighbours stages, "
          "Open3D's from the same binning then segment_plane cell by cell\n(its RANSAC "
          "iterations after the name). Error: plane depth minus the true seabed at every seabed\n"
          "sounding of those cells; a cell is off when its plane misses the seabed at its "
          "centre by more than 0.25 m.")
    print(f"  {'':<12}{'time s':>8}{'rms m':>9}{'rms, cells not off':>20}{'p99 |err| m':>13}"
          f"{'cells off':>11}")
    stats = {}
    for name, secs, flat in rows:
        err, centre, cell_of = plane_errors(flat, grid, b, cloud, cells)
        off = ~np.isfinite(centre) | (np.abs(centre) > 0.25)
        good = np.isfinite(err) & ~np.isin(cell_of, cells[off])
        fin = err[np.isfinite(err)]
        rms = float(np.sqrt(np.mean(fin**2)))
        rms_good = float(np.sqrt(np.mean(err[good] ** 2)))
        stats[name] = (secs, rms)
        print(f"  {name:<12}{secs:>8.3f}{rms:>9.4f}{rms_good:>20.4f}"
              f"{np.percentile(np.abs(fin), 99):>13.4f}{int(off.sum()):>11d}")
    ds, dr = stats["detect"]
    for name, (secs, rms) in stats.items():
        if name != "detect":
            print(f"  {name} / detect: time x{secs / ds:.1f}, rms x{rms / dr:.1f}")


if __name__ == "__main__":
    main()
