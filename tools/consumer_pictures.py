"""ParaView's Warp By Vector on a rotflow series, done with pyvista (VTK) and rendered off-screen.

What a ParaView user does with ``rotflow interpolate A B -o flow.pvd``, step by step, in VTK:

1. runs rotflow on a bent surface pair (``tests/data/bent`` g01_bent00 -> g01_bent05, or any
   ``--source``/``--target``) into ``flow.pvd`` with ``--steps``;
2. opens the ``.pvd`` with pyvista's PVDReader (it reads the collection's ``DataSet`` list and
   ``timestep`` values, as ParaView's PVD reader does, and each ``.vtp`` with VTK's XML reader),
   reads the time values and the first, middle and last steps;
3. applies Warp By Vector (``vtkWarpVector``, pyvista's ``warp_by_vector``) to the *source* (the
   ``.pvd``'s t = 0 step, float64) with the step's ``displacement`` and checks that the warped
   source is the step (printed: the largest difference relative to the shape's size), and warps
   the step by ``-displacement`` back to the source; the same warp of the SOURCE file itself is
   printed too (a float32 legacy file stays float32 through the warp: equal to float32 rounding);
4. colours the warped source by ``|velocity|``, draws arrow glyphs of ``velocity`` and the source
   and the target ghosted, and renders off-screen (VTK's own off-screen window: EGL or OSMesa, whichever this VTK
   build found; the render window class is printed) into a PNG.

Usage (from the repository root)::

    python tools/consumer_pictures.py                                  # docs/images/paraview-warp-by-vector.png
    python tools/consumer_pictures.py -o warp.png --workdir warp-work --steps 9

Exit code 0 when the picture is written and the warp check holds (1e-9 relative), 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENT = ROOT / "tests" / "data" / "bent"
DEFAULT_PNG = ROOT / "docs" / "images" / "paraview-warp-by-vector.png"
TOLERANCE = 1e-9  # relative to the shape's bounding-box diagonal


def run_rotflow(source: Path, target: Path, pvd: Path, steps: int) -> None:
    """``rotflow interpolate SOURCE TARGET -o PVD --steps N --force -q`` through ``rotflow.cli.main.main``."""
    from rotflow.cli.main import main

    code = main(["interpolate", str(source), str(target), "-o", str(pvd), "--steps", str(steps), "--force", "-q"])
    if code != 0:
        raise SystemExit(f"rotflow interpolate exited with {code}")


def read_steps(pvd: Path):
    """The ``.pvd``'s time values, its first step (the source, t = 0), the middle time and step, and
    its last step (the target), read with pyvista's PVDReader."""
    import pyvista as pv

    reader = pv.get_reader(str(pvd))  # pyvista.PVDReader; each .vtp through vtkXMLPolyDataReader
    times = list(reader.time_values)

    def at(t):
        reader.set_active_time_value(t)
        block = reader.read()
        return block[0] if isinstance(block, pv.MultiBlock) else block

    t = times[len(times) // 2]
    return times, at(times[0]), t, at(t), at(times[-1])


def warp_check(source, step) -> tuple[object, float, float]:
    """Warp the source by the step's ``displacement`` (Warp By Vector, scale 1) and the step by ``-displacement``.

    Returns the warped source and the two largest point differences (to the step, to the source),
    relative to the source's bounding-box diagonal.
    """
    src = source.copy()
    src.point_data["displacement"] = np.asarray(step.point_data["displacement"])
    src.point_data["velocity"] = np.asarray(step.point_data["velocity"])
    src.point_data["angle"] = np.asarray(step.point_data["angle"])
    warped = src.warp_by_vector("displacement", factor=1.0)
    back = step.warp_by_vector("displacement", factor=-1.0)
    size = float(np.linalg.norm(np.ptp(np.asarray(source.points, dtype=np.float64), axis=0)))
    forward = float(np.abs(np.asarray(warped.points, np.float64) - np.asarray(step.points, np.float64)).max()) / size
    backward = float(np.abs(np.asarray(back.points, np.float64) - np.asarray(source.points, np.float64)).max()) / size
    return warped, forward, backward


def _camera(points, axis: int = 1):
    """A camera looking along the shape's principal axis ``axis`` (0 longest, 2 shortest), the
    longest axis across the picture."""
    p = np.asarray(points, dtype=np.float64)
    centre = p.mean(axis=0)
    axes = np.linalg.svd(p - centre, full_matrices=False)[2]
    look, up = axes[axis], axes[[k for k in range(3) if k not in (0, axis)][0]]
    distance = 1.6 * float(np.linalg.norm(np.ptp(p, axis=0)))
    return [tuple(centre + distance * look), tuple(centre), tuple(up)]


def render(source, target, warped, t: float, png: Path, *, size=(960, 600), view_axis: int = 1) -> str:
    """Render the ghosted source and target, the warped source coloured by |velocity| and velocity
    glyphs, off-screen.

    Returns the class name of VTK's render window (how the picture was made).
    """
    import pyvista as pv

    warped = warped.copy()
    velocity = np.asarray(warped.point_data["velocity"])
    speed = np.linalg.norm(velocity, axis=1)
    warped.point_data["speed"] = speed
    every = max(1, warped.n_points // 120)  # about 120 arrows
    picked = pv.PolyData(np.asarray(warped.points)[::every])
    picked.point_data["velocity"] = velocity[::every]
    scale = 0.15 * float(np.linalg.norm(np.ptp(np.asarray(source.points), axis=0))) / float(speed.max())
    arrows = picked.glyph(orient="velocity", scale="velocity", factor=scale, geom=pv.Arrow())

    pl = pv.Plotter(off_screen=True, window_size=list(size))
    pl.set_background("white")
    pl.add_mesh(source, color="#8a8a8a", opacity=0.25)
    pl.add_mesh(target, color="#3060c0", style="wireframe", opacity=0.6, line_width=1)
    pl.add_mesh(warped, scalars="speed", cmap="viridis", smooth_shading=True,
                scalar_bar_args={"title": "speed", "color": "black", "vertical": True,
                                 "position_x": 0.87, "position_y": 0.2, "height": 0.6, "width": 0.05})
    pl.add_mesh(arrows, color="#c02828")
    pl.add_text(f"SOURCE warped by the step's displacement (t = {t:g}), which is the step;\n"
                "arrows: velocity; SOURCE grey, TARGET blue wireframe",
                font_size=10, color="black", position="upper_left")
    pl.camera_position = _camera(source.points, view_axis)
    pl.reset_camera_clipping_range()
    pl.screenshot(str(png))
    window = type(pl.render_window).__name__
    pl.close()
    return window


def main(argv=None) -> int:
    """Run the steps above and print what each gave; 0 when the warp check holds and the PNG is written."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_PNG, help="the PNG to write")
    parser.add_argument("--source", type=Path, default=BENT / "g01_bent00.vtk")
    parser.add_argument("--target", type=Path, default=BENT / "g01_bent05.vtk")
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--workdir", type=Path, help="where flow.pvd is written (default: a temporary folder)")
    args = parser.parse_args(argv)

    import pyvista as pv

    with tempfile.TemporaryDirectory() as tmp:
        work = args.workdir or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        pvd = work / "flow.pvd"
        run_rotflow(args.source, args.target, pvd, args.steps)
        times, source, t, step, target = read_steps(pvd)
        print(f"{pvd.name}: {len(times)} steps, times {times}; step at t = {t}: {step.n_points} points, "
              f"arrays {sorted(step.point_data.keys())}")
        warped, forward, backward = warp_check(source, step)
        ok = forward <= TOLERANCE and backward <= TOLERANCE
        print(f"Warp By Vector: the t = 0 step + displacement vs the step: {forward:.2e}; the step - displacement vs "
              f"the t = 0 step: {backward:.2e} (largest point difference / bounding-box diagonal; at most "
              f"{TOLERANCE:g}: {'holds' if ok else 'FAILS'})")
        original = pv.read(args.source)
        _, rounded, _ = warp_check(original, step)
        print(f"  the same warp of {args.source.name} itself ({original.points.dtype} points, which the warp keeps): "
              f"{rounded:.2e}, its float rounding")
        args.output.parent.mkdir(parents=True, exist_ok=True)
        window = render(source, target, warped, t, args.output)
        print(f"rendered off-screen by VTK {pv.vtk_version_info.major}.{pv.vtk_version_info.minor} "
              f"({window}) into {args.output} ({args.output.stat().st_size / 1024:.0f} kB)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
