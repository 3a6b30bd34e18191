"""arbor's Python package against the best Python options, in one run, on the same rays and
points: Open3D's RaycastingScene (Embree 4 inside) and trimesh with embreex (Embree 4).

    python crates/arbor-py/bench/bench.py --scenes ../shared/scenes --out docs/python

Timing (on the bunny, as issue 11's table): 1M random rays (origins uniform in 1.2 times the
mesh's box, directions uniform on the sphere) and 200k points uniform in that box, at 1 and 2
threads, the median of --runs runs after one warm-up. trimesh's closest point and signed
distance run on a sample (--slow-points) because they are pure Python; their rate is scaled,
not their answers. Each tree is built before timing (building is not what is compared).

Answers (on every shared scene): closest hits against Open3D's, ray by ray (the same
triangle, or the same distance where two triangles tie); any hit against Open3D's and
embreex's; closest points against a numpy brute force over every triangle; inside/outside
against Open3D's occupancy and embreex's contains (which count ray crossings, so they may
differ beside holes: the share is reported, not asserted).

Writes report.md, results.json and rates.svg/.png into --out.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import arbor

try:
    import open3d as o3d
except ImportError as e:  # pragma: no cover - the wrapper script installs it
    sys.exit(f"bench: Open3D is needed ({e}); run scripts/bench-python")
import trimesh

SCENES = [
    "suzanne",
    "fandisk",
    "stanford-bunny",
    "dabrovic-sponza",
    "sibenik",
    "ogre",
    "igea",
    "conference",
]


def load(path: Path):
    m = trimesh.load(path, force="mesh", process=False)
    return np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int64), m


def box_of(v):
    lo, hi = v.min(0), v.max(0)
    return (lo + hi) / 2, (hi - lo) * 1.2


def random_rays(v, n, seed):
    rng = np.random.default_rng(seed)
    c, e = box_of(v)
    o = (c + (rng.random((n, 3)) - 0.5) * e).astype(np.float32)
    d = rng.normal(size=(n, 3))
    d = (d / np.linalg.norm(d, axis=1, keepdims=True)).astype(np.float32)
    return o, d


def random_points(v, n, seed):
    rng = np.random.default_rng(seed)
    c, e = box_of(v)
    return (c + (rng.random((n, 3)) - 0.5) * e).astype(np.float32)


def median_seconds(fn, runs):
    fn()  # warm-up (and first-use builds, such as arbor's winding-number tree)
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


class Open3D:
    def __init__(self, v, f):
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(v), o3d.core.Tensor(f.astype(np.uint32)))

    @staticmethod
    def rays(o, d):
        return o3d.core.Tensor(np.hstack([o, d]).astype(np.float32))

    def closest_hits(self, rays, threads):
        r = self.scene.cast_rays(rays, nthreads=threads)
        return r["t_hit"].numpy(), r["primitive_ids"].numpy().astype(np.int64)

    def any_hits(self, rays, threads):
        return self.scene.test_occlusions(rays, nthreads=threads).numpy()

    def closest_points(self, q, threads):
        r = self.scene.compute_closest_points(q, nthreads=threads)
        return r["points"].numpy(), r["primitive_ids"].numpy()

    def signed_distance(self, q, threads):
        return self.scene.compute_signed_distance(q, nthreads=threads).numpy()

    def occupancy(self, q, threads):
        return self.scene.compute_occupancy(q, nthreads=threads).numpy() > 0.5


def brute_closest_distance(v, f, p):
    """The distance from each point to the nearest triangle, over every triangle, in
    float64 (Ericson's regions, vectorised over the triangles)."""
    a, b, c = (v[f[:, k]].astype(np.float64) for k in range(3))
    ab, ac = b - a, c - a
    out = np.empty(len(p))
    for i, q in enumerate(p.astype(np.float64)):
        ap = q - a
        d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
        bp = q - b
        d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
        cp = q - c
        d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
        va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
        with np.errstate(divide="ignore", invalid="ignore"):
            # Closest point by region: corners, edges, else the face.
            denom = va + vb + vc
            v_face, w_face = vb / denom, vc / denom
            t_ab = np.clip(d1 / (d1 - d3), 0, 1)
            t_ac = np.clip(d2 / (d2 - d6), 0, 1)
            t_bc = np.clip((d4 - d3) / ((d4 - d3) + (d5 - d6)), 0, 1)
        cands = []
        face = (va >= 0) & (vb >= 0) & (vc >= 0) & (denom > 0)
        cands.append(np.where(face, np.linalg.norm(a + ab * v_face[:, None] + ac * w_face[:, None] - q, axis=1), np.inf))
        for s, e, t in ((a, b, t_ab), (a, c, t_ac), (b, c, t_bc)):
            t = np.nan_to_num(t, nan=0.0)
            cands.append(np.linalg.norm(s + (e - s) * t[:, None] - q, axis=1))
        for corner in (a, b, c):
            cands.append(np.linalg.norm(corner - q, axis=1))
        out[i] = np.min(np.minimum.reduce(cands))
    return out


def timing(path: Path, runs: int, n_rays: int, n_points: int, slow_points: int):
    v, f, tm = load(path)
    mesh = arbor.Mesh(v, f)
    o3 = Open3D(v, f)
    o, d = random_rays(v, n_rays, 1)
    p = random_points(v, n_points, 2)
    rays = Open3D.rays(o, d)
    q = o3d.core.Tensor(p)
    em = trimesh.Trimesh(v.astype(np.float64), f, process=False)
    ray = trimesh.ray.ray_pyembree.RayMeshIntersector(em)
    o64, d64 = o.astype(np.float64), d.astype(np.float64)
    small = p[:slow_points].astype(np.float64)
    rows = []

    def row(query, who, threads, seconds, n):
        rows.append(dict(query=query, contender=who, threads=threads, seconds=seconds, count=n, rate=n / seconds))

    # trimesh + embreex take no thread count: measured once, shown in both columns.
    trimesh_rates = {
        "closest hit": (median_seconds(lambda: ray.intersects_first(o64, d64), runs), n_rays),
        "any hit": (median_seconds(lambda: ray.intersects_any(o64, d64), runs), n_rays),
        "inside/outside": (median_seconds(lambda: ray.contains_points(p.astype(np.float64)), runs), n_points),
        "closest point": (median_seconds(lambda: trimesh.proximity.closest_point(em, small), max(1, runs // 2)), slow_points),
        "signed distance": (median_seconds(lambda: trimesh.proximity.signed_distance(em, small), max(1, runs // 2)), slow_points),
    }
    for threads in (1, 2):
        row("closest hit", "arbor", threads, median_seconds(lambda: mesh.intersect(o, d, threads=threads), runs), n_rays)
        row("closest hit", "open3d", threads, median_seconds(lambda: o3.closest_hits(rays, threads), runs), n_rays)
        row("any hit", "arbor", threads, median_seconds(lambda: mesh.occluded(o, d, threads=threads), runs), n_rays)
        row("any hit", "open3d", threads, median_seconds(lambda: o3.any_hits(rays, threads), runs), n_rays)
        row("closest point", "arbor", threads, median_seconds(lambda: mesh.closest_point(p, threads=threads), runs), n_points)
        row("closest point", "open3d", threads, median_seconds(lambda: o3.closest_points(q, threads), runs), n_points)
        row("signed distance", "arbor", threads, median_seconds(lambda: mesh.signed_distance(p, threads=threads), runs), n_points)
        row("signed distance", "open3d", threads, median_seconds(lambda: o3.signed_distance(q, threads), runs), n_points)
        row("inside/outside", "arbor", threads, median_seconds(lambda: mesh.contains(p, threads=threads), runs), n_points)
        row("inside/outside", "open3d", threads, median_seconds(lambda: o3.occupancy(q, threads), runs), n_points)
        for query, (seconds, n) in trimesh_rates.items():
            row(query, "trimesh+embreex", threads, seconds, n)
    return rows


def agreement(path: Path, n_rays: int, n_points: int, brute_points: int):
    v, f, _ = load(path)
    mesh = arbor.Mesh(v, f)
    o3 = Open3D(v, f)
    o, d = random_rays(v, n_rays, 3)
    rays = Open3D.rays(o, d)
    hits = mesh.intersect(o, d)
    t_o3, prim_o3 = o3.closest_hits(rays, 0)
    hit_a, hit_o = hits.prim >= 0, np.isfinite(t_o3)
    same_t = np.isclose(hits.t, t_o3, rtol=1e-4, atol=1e-6 * float(np.abs(v).max()))
    closest_agree = (~hit_a & ~hit_o) | (hit_a & hit_o & ((hits.prim == prim_o3) | same_t))
    any_a = mesh.occluded(o, d)
    any_o3 = o3.any_hits(rays, 0)
    em = trimesh.Trimesh(v.astype(np.float64), f, process=False)
    ray = trimesh.ray.ray_pyembree.RayMeshIntersector(em)
    any_em = ray.intersects_any(o.astype(np.float64), d.astype(np.float64))
    p = random_points(v, n_points, 4)
    inside = mesh.contains(p)
    occ = o3.occupancy(o3d.core.Tensor(p), 0)
    sample = p[:brute_points]
    near = mesh.closest_point(sample)
    brute = brute_closest_distance(v, f, sample)
    size = float(np.linalg.norm(v.max(0) - v.min(0)))
    near_o3, _ = o3.closest_points(o3d.core.Tensor(sample), 0)
    return dict(
        scene=path.stem,
        triangles=len(f),
        rays=n_rays,
        closest_hit_agree=float(closest_agree.mean()),
        closest_hit_disagree=int((~closest_agree).sum()),
        any_hit_agree_open3d=float((any_a == any_o3).mean()),
        any_hit_agree_embreex=float((any_a == any_em).mean()),
        points=n_points,
        inside_agree_open3d=float((inside == occ).mean()),
        brute_points=len(sample),
        closest_point_max_error=float(np.max(np.abs(near.distance - brute)) / size),
        open3d_closest_point_max_error=float(np.max(np.abs(np.linalg.norm(near_o3 - sample, axis=1) - brute)) / size),
    )


def chart(rows, out: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    queries = ["closest hit", "any hit", "closest point", "signed distance", "inside/outside"]
    who = ["arbor", "open3d", "trimesh+embreex"]
    colours = {"arbor": "#2a7f62", "open3d": "#4c72b0", "trimesh+embreex": "#c44e52"}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    for ax, threads in zip(axes, (1, 2)):
        x = np.arange(len(queries))
        for k, w in enumerate(who):
            rate = [next((r["rate"] for r in rows if r["query"] == q and r["contender"] == w and r["threads"] == threads), np.nan) for q in queries]
            ax.bar(x + (k - 1) * 0.27, np.array(rate) / 1e6, 0.27, label=w, color=colours[w])
        ax.set_xticks(x, queries, rotation=15)
        ax.set_yscale("log")
        ax.set_title(f"stanford-bunny, {threads} thread{'s' if threads > 1 else ''}")
        ax.grid(axis="y", which="both", alpha=0.3)
    axes[0].set_ylabel("million rays or points per second (log scale)")
    axes[0].legend(loc="lower left")
    fig.suptitle("Python ray and point queries: higher is better")
    fig.tight_layout()
    for ext in ("svg", "png"):
        fig.savefig(out / f"rates.{ext}", dpi=110)


def report(rows, agree, out: Path, args):
    lines = [
        "# arbor from Python against Open3D and trimesh + embreex",
        "",
        f"Measured by `{' '.join(sys.argv)}` (wrapped by `scripts/bench-python`), on "
        f"{platform.machine()} ({os.cpu_count()} cores) with Python {platform.python_version()}, numpy {np.__version__}, "
        f"Open3D {o3d.__version__}, trimesh {trimesh.__version__}, embreex "
        f"{__import__('embreex').__version__}, arbor built from this repository. Median of "
        f"{args.runs} runs after a warm-up; trees built before timing. "
        f"{args.rays:,} random rays and {args.points:,} random points on stanford-bunny; "
        f"trimesh's closest point and signed distance on {args.slow_points:,} of the points "
        "(rate scaled). trimesh + embreex take no thread count: the same figure in both columns.",
        "",
        "![rates](rates.svg)",
        "",
        "| query | threads | arbor | Open3D | trimesh + embreex | arbor / Open3D | arbor / trimesh |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    unit = {"closest hit": "Mrays/s", "any hit": "Mrays/s"}
    for q in ["closest hit", "any hit", "closest point", "signed distance", "inside/outside"]:
        for threads in (1, 2):
            get = lambda w: next(r["rate"] for r in rows if r["query"] == q and r["contender"] == w and r["threads"] == threads)
            a, o, t = get("arbor"), get("open3d"), get("trimesh+embreex")
            u = unit.get(q, "Mpoints/s")
            lines.append(f"| {q} ({u}) | {threads} | {a / 1e6:.3f} | {o / 1e6:.3f} | {t / 1e6:.4f} | {a / o:.2f} | {a / t:.1f} |")
    lines += [
        "",
        "## Answers, every shared scene",
        "",
        "Closest hits agree when both miss, or both hit the same triangle or at the same distance "
        "(rtol 1e-4: two triangles sharing an edge tie). Closest-point error is the largest "
        "difference in distance from a numpy brute force over every triangle, over the scene's "
        "diagonal. Inside/outside is compared with Open3D's occupancy (one ray's crossings), "
        "which differs beside holes and in open scenes, where arbor's winding number is the "
        "answer it defines.",
        "",
        "| scene | triangles | closest hit agree | disagreeing rays | any hit = Open3D | any hit = embreex | inside = Open3D occupancy | closest point error (arbor) | (Open3D) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for a in agree:
        lines.append(
            f"| {a['scene']} | {a['triangles']:,} | {100 * a['closest_hit_agree']:.4f} % | {a['closest_hit_disagree']} of {a['rays']:,} | "
            f"{100 * a['any_hit_agree_open3d']:.3f} % | {100 * a['any_hit_agree_embreex']:.3f} % | {100 * a['inside_agree_open3d']:.2f} % | "
            f"{a['closest_point_max_error']:.1e} | {a['open3d_closest_point_max_error']:.1e} |"
        )
    (out / "report.md").write_text("\n".join(lines) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=Path, default=Path("../shared/scenes"))
    ap.add_argument("--out", type=Path, default=Path("docs/python"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--rays", type=int, default=1_000_000)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--slow-points", type=int, default=2_000)
    ap.add_argument("--agree-rays", type=int, default=200_000)
    ap.add_argument("--agree-points", type=int, default=100_000)
    ap.add_argument("--brute-points", type=int, default=100)
    ap.add_argument("--only", default="", help="comma-separated scenes for the answers (default: all)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    bunny = args.scenes / "stanford-bunny.obj"
    if not bunny.exists():
        sys.exit(f"bench: {bunny} not found (--scenes)")
    print("timing on stanford-bunny ...", flush=True)
    rows = timing(bunny, args.runs, args.rays, args.points, args.slow_points)
    for r in rows:
        print(f"  {r['query']:16} {r['contender']:16} {r['threads']} thread(s): {r['rate'] / 1e6:9.4f} M/s", flush=True)
    names = [s for s in SCENES if not args.only or s in args.only.split(",")]
    agree = []
    for name in names:
        path = args.scenes / f"{name}.obj"
        if not path.exists():
            print(f"  {name}: absent, skipped", flush=True)
            continue
        print(f"answers on {name} ...", flush=True)
        agree.append(agreement(path, args.agree_rays, args.agree_points, args.brute_points))
        print("  ", agree[-1], flush=True)
    (args.out / "results.json").write_text(json.dumps(dict(timing=rows, answers=agree), indent=1))
    chart(rows, args.out)
    report(rows, agree, args.out, args)
    print(f"wrote {args.out}/report.md, results.json, rates.svg, rates.png")


if __name__ == "__main__":
    main()
