"""
SE(3): a rigid-body motion from noisy pose measurements
=======================================================

A tumbling body flies along a curved path; a tracker reports its pose (orientation
and position) at 60 irregular times, with about 3° of orientation noise and 2 cm of
position noise per axis.  The fit is one C¹ Bézier curve on SE(3) = SO(3) × ℝ³ (product
metric: rotation angle in radians and position in metres weigh alike), so the
smoothed orientation and position come out together, with continuous angular and
linear velocities.

Run: ``python examples/se3_rigid_motion.py [--out se3_rigid_motion.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np

import casteljau
from casteljau import FittingProblem, Rotations, SpecialEuclidean

# %%
# The motion and the measurements
# -------------------------------
# ``SpecialEuclidean(3).point(R, x)`` packs a rotation matrix and a position into one
# point of SE(3); ``rotation`` and ``translation`` unpack it.


def axis_angle(vectors: np.ndarray) -> np.ndarray:
    """Rotation matrices exp(hat(v)) of axis-angle vectors, shape ``(..., 3, 3)``."""
    zero = np.zeros(vectors.shape[:-1])
    a, b, c = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    hat = np.stack(
        [np.stack([zero, -c, b], -1), np.stack([c, zero, -a], -1), np.stack([-b, a, zero], -1)], -2
    )
    return Rotations(3).exp(np.broadcast_to(np.eye(3), hat.shape), hat)


def true_pose(se3: SpecialEuclidean, t: np.ndarray):
    """Spinning about a slowly precessing axis while flying a rising arc."""
    spin = np.stack([0.3 * np.sin(0.5 * t), 0.2 * np.cos(0.4 * t), np.ones_like(t)], -1)
    spin *= (1.2 * t)[:, None] / np.linalg.norm(spin, axis=-1, keepdims=True)
    position = np.stack([2.0 * np.cos(0.6 * t), 2.0 * np.sin(0.6 * t), 0.3 * t], -1)
    return se3.point(axis_angle(spin), position)


# %%
# The fit
# -------
# Eight segments and λ = 50 (times in seconds, positions in metres).


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(2)
    se3 = SpecialEuclidean(3)
    t = np.sort(rng.uniform(0.0, 5.0, 60))
    truth = true_pose(se3, t)
    rotation_noise = axis_angle(np.radians(3.0) * rng.standard_normal((len(t), 3)) / np.sqrt(3))
    measured_rotation = se3.rotation(truth) @ rotation_noise
    measured_position = se3.translation(truth) + 0.02 * rng.standard_normal((len(t), 3))
    data = se3.point(measured_rotation, measured_position)

    options = dict(lam=50.0, segments=8, samples=401)
    problem = FittingProblem(se3, data, t, **options)
    initial = problem.cost(problem.initial_point(tangent=False))
    result = casteljau.fit(se3, data, t, **options)

    s = np.linspace(t[0], t[-1], 300)
    fitted, exact = result.curve(s), true_pose(se3, s)
    so3 = Rotations(3)
    angle_fit = np.degrees(so3.dist(se3.rotation(fitted), se3.rotation(exact)))
    angle_data = np.degrees(so3.dist(measured_rotation, se3.rotation(truth)))
    pos_fit = np.linalg.norm(se3.translation(fitted) - se3.translation(exact), axis=-1)
    pos_data = np.linalg.norm(measured_position - se3.translation(truth), axis=-1)
    if verbose:
        print(f"SE(3): {len(t)} noisy poses, {options}")
        print(f"  initial cost {initial:.6g}  ->  final cost {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(
            f"  RMS orientation error: data {np.sqrt(np.mean(angle_data**2)):.2f}°, "
            f"curve {np.sqrt(np.mean(angle_fit**2)):.2f}°"
        )
        print(
            f"  RMS position error:    data {100 * np.sqrt(np.mean(pos_data**2)):.2f} cm, "
            f"curve {100 * np.sqrt(np.mean(pos_fit**2)):.2f} cm"
        )
        print("  homogeneous matrix of the fitted pose at t = 2.5:")
        print(np.array2string(se3.to_matrix(result.curve(2.5)), precision=3, suppress_small=True))
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": float(np.sqrt(np.mean(angle_data**2))),
        "error_fit": float(np.sqrt(np.mean(angle_fit**2))),
        "curves": (t, angle_data, pos_data, s, angle_fit, pos_fit),
        "positions": measured_position,
        "result": result,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The picture
# -----------
# Left: the fitted path with the body's frame (x red, y green, z blue) at 17 times,
# drawn by :func:`casteljau.plot.plot_frames`, and the measured positions (dots).
# Right: the orientation and position errors of the measurements (dots) and of the
# fitted curve (line) against the true motion.


def draw(found: dict):
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_frames

    t, angle_data, pos_data, s, angle_fit, pos_fit = found["curves"]
    fig = plt.figure(figsize=(11, 5), layout="constrained")
    left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1.0])
    # the measured frames would crowd the picture: their positions only, as dots
    ax = plot_frames(found["result"], ax=left.add_subplot(projection="3d"), data=False)
    ax.scatter(*found["positions"].T, color="black", s=6, depthshade=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("fitted path and frames; dots: measured positions")
    axes = right.subplots(2, 1, sharex=True)
    axes[0].plot(t, angle_data, "o", ms=3.5, color="black", label="measurements")
    axes[0].plot(s, angle_fit, color="C0", lw=1.8, label="fit on SE(3)")
    axes[0].set_ylabel("orientation error (°)")
    axes[0].legend(fontsize="small", loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2)
    axes[1].plot(t, 100 * pos_data, "o", ms=3.5, color="black")
    axes[1].plot(s, 100 * pos_fit, color="C0", lw=1.8)
    axes[1].set_ylabel("position error (cm)")
    axes[1].set_xlabel("t (s)")
    axes[1].set_xlim(s[0], s[-1])
    for a in axes:
        a.set_ylim(bottom=0.0)
    return fig


# %%
# Run
# ---

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="SE(3): a rigid-body motion from noisy poses")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
