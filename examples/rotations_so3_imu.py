"""
Orientations of a tumbling body on SO(3), against scipy's RotationSpline
========================================================================

An inertial measurement unit (IMU) on a freely tumbling body reports its orientation
as unit quaternions ``(x, y, z, w)`` (scalar last, as scipy) at 50 irregular times over
8 s, from its own sensor fusion, with about 2° of error.  A quaternion and its negative
are the same rotation, and fusion filters flip between the two: about half of these
come negated.

:func:`casteljau.quaternions_to_matrices` turns them into rotation matrices (either
sign gives the same matrix), and a C¹ cubic Bézier curve on ``Rotations(3)`` is fitted
with λ chosen by GCV.  The metric is the one in which the distance is the rotation
angle, so the speed of the curve is the body's angular speed ‖ω‖ in rad/s.

For comparison, ``scipy.spatial.transform.RotationSpline`` interpolates the same
orientations (through every measurement, with continuous angular velocity and
acceleration), and so does :func:`casteljau.interpolate` (the C¹ Bézier curve of
least acceleration through them).  Interpolating curves carry the measurement error
into the angular velocity; the smoothing fit does not.

Run: ``python examples/rotations_so3_imu.py [--out rotations_so3_imu.png]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation, RotationSpline

import casteljau
from casteljau import Rotations

SO3 = Rotations(3)

# %%
# The motion and the measurements
# -------------------------------
# Torque-free motion of a symmetric top: the body spins about its own z axis at
# 1.1 rad/s while that axis precesses about the vertical at 0.6 rad/s, tilted by 35°.
# Its orientation is the product ``Rz(0.6 t) Rx(35°) Rz(1.1 t)``; the angular speed is
# constant.


def true_orientation(t: np.ndarray) -> Rotation:
    t = np.asarray(t, dtype=float)
    tilt = np.full_like(t, np.radians(35.0))
    return Rotation.from_euler("ZXZ", np.stack([0.6 * t, tilt, 1.1 * t], axis=-1))


def measure(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """50 irregular times and noisy quaternions, half of them negated."""
    t = np.sort(rng.uniform(0.0, 8.0, 50))
    error = Rotation.from_rotvec(np.radians(2.0) * rng.standard_normal((len(t), 3)) / np.sqrt(3))
    q = (true_orientation(t) * error).as_quat()  # error in the body frame
    return t, q * rng.choice([-1.0, 1.0], (len(t), 1))


# %%
# Fit, interpolate, compare
# -------------------------
# ``casteljau.fit`` takes the times first and the matrices as an array of shape
# ``(50, 3, 3)`` (a scipy ``Rotation`` works too).  The errors are angles to the true
# orientation, on a fine grid of times between the measurements.


def main(verbose: bool = True, out: str | None = None) -> dict:
    rng = np.random.default_rng(7)
    t, quaternions = measure(rng)
    matrices = casteljau.quaternions_to_matrices(quaternions)

    result = casteljau.fit(SO3, matrices, t, time_unit="s")  # λ by GCV; t in seconds
    through = casteljau.interpolate(SO3, matrices, t, time_unit="s")
    spline = RotationSpline(t, Rotation.from_quat(quaternions))

    s = np.linspace(t[0], t[-1], 801)
    truth = true_orientation(s).as_matrix()

    def error(rotations):  # degrees, along s
        return np.degrees(SO3.dist(rotations, truth))

    errors = {
        "fit": error(result.curve(s)),
        "interpolate": error(through.curve(s)),
        "scipy": error(spline(s).as_matrix()),
    }
    data_error = np.degrees(SO3.dist(matrices, true_orientation(t).as_matrix()))
    # |ω|² = a² + b² + 2ab cos(tilt) for precession a, spin b: constant
    true_speed = float(np.sqrt(0.6**2 + 1.1**2 + 2 * 0.6 * 1.1 * np.cos(np.radians(35.0))))
    speeds = {
        "fit": result.curve.speed(s),
        "interpolate": through.curve.speed(s),
        "scipy": np.linalg.norm(spline(s, 1), axis=-1),
    }
    problem = result.problem  # at the chosen λ
    initial = problem.cost(problem.initial_point(tangent=False))
    rms = {k: float(np.sqrt(np.mean(v**2))) for k, v in errors.items()}
    if verbose:
        print(f"SO(3): {len(t)} noisy orientations over {t[-1] - t[0]:.1f} s")
        print(f"  λ = {result.lam:.4g} by GCV; initial cost {initial:.6g} -> {result.cost:.6g}")
        print(f"  iterations {result.iterations}, stopped: {result.reason}")
        print(f"  RMS angle to the truth: measurements {np.sqrt(np.mean(data_error**2)):.2f}°")
        for name, value in rms.items():
            spread = np.std(speeds[name])
            print(f"    {name:12s} {value:.2f}°   angular speed ±{spread:.2f} rad/s (std)")
        print(f"  true angular speed {true_speed:.3f} rad/s")
    found = {
        "initial_cost": initial,
        "final_cost": result.cost,
        "iterations": result.iterations,
        "reason": result.reason,
        "error_data": float(np.sqrt(np.mean(data_error**2))),
        "error_fit": rms["fit"],
        "errors": errors,
        "speeds": speeds,
        "true_speed": true_speed,
        "s": s,
        "t": t,
        "data_error": data_error,
        "result": result,
    }
    if out is not None:
        from casteljau.plot import save_figure

        save_figure(draw(found), out)
    return found


# %%
# The picture
# -----------
# Top: the measured orientations and the fitted curve as frames of three axes (x red,
# y green, z blue) along time, drawn by :func:`casteljau.plot.plot_frames`.  Middle:
# the angle between each curve and the true orientation.  Bottom: the angular speed.


def draw(found: dict):
    import matplotlib.pyplot as plt

    from casteljau.plot import plot_frames

    s, t = found["s"], found["t"]
    fig, axes = plt.subplots(
        3, 1, figsize=(9, 8), layout="constrained", height_ratios=[0.8, 1.0, 1.0]
    )
    plot_frames(found["result"], ax=axes[0], samples=17)
    axes[0].set_title("measured orientations (top row) and the fit (bottom row)")
    styles = {
        "fit": ("casteljau.fit, λ by GCV", "C0", "-", 1.8),
        "interpolate": ("casteljau.interpolate", "C1", "--", 1.2),
        "scipy": ("scipy RotationSpline", "C3", ":", 1.4),
    }
    axes[1].plot(t, found["data_error"], "o", ms=3.5, color="black", label="measurements")
    for key, (label, colour, style, width) in styles.items():
        axes[1].plot(s, found["errors"][key], style, color=colour, lw=width, label=label)
    axes[1].set_ylabel("angle to the truth (°)")
    axes[1].set_ylim(bottom=0.0)
    axes[1].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    axes[2].axhline(found["true_speed"], color="0.7", lw=4, label="truth")
    for key, (label, colour, style, width) in styles.items():
        axes[2].plot(s, found["speeds"][key], style, color=colour, lw=width, label=label)
    axes[2].set_ylabel("angular speed |ω| (rad/s)")
    axes[2].set_ylim(bottom=0.0)
    axes[2].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for ax in axes[1:]:
        ax.set_xlim(s[0], s[-1])
        ax.set_xlabel("t (s)")
    return fig


# %%
# Run
# ---
# The interpolating curves pass through every measurement, errors included, so their
# angular speed jumps by far more than the body's, which is constant; the fitted curve
# stays closer to the truth than the measurements and keeps a nearly steady speed.

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Orientations of a tumbling body on SO(3)")
    parser.add_argument("--out", help="write the picture to this PNG instead of showing it")
    args = parser.parse_args()
    found = main(out=args.out)
    if args.out is None:
        import matplotlib.pyplot as plt

        draw(found)
        plt.show()
