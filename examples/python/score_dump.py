#!/usr/bin/python3
"""Scores an `ego4o eval recon|capture --dump DIR` joint dump independently of the C++ metrics.

    /usr/bin/python3 examples/python/score_dump.py DIR/recon.json [DIR/H.json ...] [--json OUT]
        [--windows DATASET/val/windows.json]

Needs only numpy (Debian: python3-numpy). The metrics follow docs/RESULTS.md: MPJPE subtracts joint 0 per frame
from both skeletons (no rotation alignment) and averages the L2 error over the 22 joints and all frames pooled
over windows; PA-MPJPE aligns each predicted frame to the ground truth with a similarity transform (Umeyama);
jitter is the mean norm of the third difference of the global predicted positions times fps^3, in km/s^3, at
the dump's own frame rate. The dump format is in docs/TRAINING.md ("Joint dumps").

It also reports a diagnostic the C++ evaluation does not: the MPJPE after the best rotation of each predicted
frame about the vertical axis through the root (yaw_aligned_mpjpe_mm). The gap between it and the MPJPE is
what a wrong heading costs, the one rotation the paper's MPJPE does not align. With --windows (the split's
windows.json from the dataset the dump was evaluated on) it also scores each subject on its own.
"""
import argparse
import json
import os
import sys

import numpy as np


def read_dump(header_path):
    with open(header_path) as f:
        header = json.load(f)
    if header.get("format") != "ego4o-joint-dump" or header.get("version") != 1:
        raise ValueError(f"{header_path}: not an ego4o-joint-dump version 1 header")
    n, t, j = header["windows"], header["frames"], header["joints"]
    data_path = os.path.join(os.path.dirname(header_path), header["data"])
    data = np.fromfile(data_path, dtype="<f4")
    if data.size != n * 2 * t * j * 3:
        raise ValueError(f"{data_path}: {data.size} floats, the header says {n} x 2 x {t} x {j} x 3")
    return header, data.reshape(n, 2, t, j, 3).astype(np.float64)


def umeyama_align(src, dst):
    """Aligns src [J, 3] onto dst [J, 3] with the least-squares similarity transform (Umeyama 1991)."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    s, d = src - mu_s, dst - mu_d
    cov = d.T @ s / len(src)
    u, sig, vt = np.linalg.svd(cov)
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1
    rot = u @ sign @ vt
    var_s = (s ** 2).sum() / len(src)
    scale = np.trace(np.diag(sig) @ sign) / var_s if var_s > 0 else 1.0
    return scale * s @ rot.T + mu_d


def score(header, data):
    """The metrics of one dump, or of any subset of its windows (data [n, 2, T, J, 3])."""
    gt, pred = data[:, 0], data[:, 1]  # [N, T, J, 3]
    rel_err = np.linalg.norm((pred - pred[:, :, :1]) - (gt - gt[:, :, :1]), axis=-1)  # [N, T, J]
    frames = gt.shape[0] * gt.shape[1]
    # Best yaw per frame (Y up): the angle that rotates the root-relative prediction onto the ground truth
    # in the horizontal plane, in closed form.
    g, p = gt - gt[:, :, :1], pred - pred[:, :, :1]
    yaw = np.arctan2((p[..., 2] * g[..., 0] - p[..., 0] * g[..., 2]).sum(-1),
                     (p[..., 0] * g[..., 0] + p[..., 2] * g[..., 2]).sum(-1))[..., None]
    q = p.copy()
    q[..., 0] = np.cos(yaw) * p[..., 0] + np.sin(yaw) * p[..., 2]
    q[..., 2] = -np.sin(yaw) * p[..., 0] + np.cos(yaw) * p[..., 2]
    pa_sum = 0.0
    for w in range(gt.shape[0]):
        for t in range(gt.shape[1]):
            pa_sum += np.linalg.norm(umeyama_align(pred[w, t], gt[w, t]) - gt[w, t], axis=-1).mean()
    fps = float(header["fps"])

    def jitter(x):
        d3 = x[:, 3:] - 3 * x[:, 2:-1] + 3 * x[:, 1:-2] - x[:, :-3]
        return float(np.linalg.norm(d3, axis=-1).mean() * fps ** 3 / 1000.0) if d3.size else 0.0

    return {
        "windows": int(gt.shape[0]),
        "frames": int(frames),
        "mpjpe_mm": float(1000.0 * rel_err.mean()),
        "pa_mpjpe_mm": float(1000.0 * pa_sum / frames),
        "yaw_aligned_mpjpe_mm": float(1000.0 * np.linalg.norm(q - g, axis=-1).mean()),
        "mean_abs_yaw_error_deg": float(np.degrees(np.abs(yaw)).mean()),
        "global_mpjpe_mm": float(1000.0 * np.linalg.norm(pred - gt, axis=-1).mean()),
        "jitter_km_s3": jitter(pred),
        "gt_jitter_km_s3": jitter(gt),
    }


def subjects_of(windows_path, header):
    """The subject of each window of a dump, from the split's windows.json and the dump's window_ids."""
    with open(windows_path) as f:
        subjects = json.load(f).get("subject")
    if not isinstance(subjects, list):
        raise ValueError(f"{windows_path}: not a split's windows.json (it has no 'subject' list)")
    ids = header["window_ids"]
    if any(not 0 <= i < len(subjects) for i in ids):
        raise ValueError(f"{windows_path}: has {len(subjects)} windows, the dump refers to window {max(ids)}")
    return [subjects[i] for i in ids]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("headers", nargs="+", help="dump headers (<name>.json) written by --dump")
    ap.add_argument("--json", help="write the scores to this file, keyed by dump name")
    ap.add_argument("--windows", help="the split's windows.json: add per-subject scores")
    args = ap.parse_args()
    out = {}
    for path in args.headers:
        try:
            header, data = read_dump(path)
            subjects = subjects_of(args.windows, header) if args.windows else None
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as e:
            print(f"score_dump: {e}", file=sys.stderr)
            return 1
        out[header["name"]] = s = score(header, data)
        print_line(header["name"], s)
        if subjects:
            s["per_subject"] = {}
            for name in sorted(set(subjects)):
                rows = [i for i, x in enumerate(subjects) if x == name]
                s["per_subject"][name] = sub = score(header, data[rows])
                print_line("  " + name, sub)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    return 0


def print_line(name, s):
    print(f"{name:<16} {s['windows']:4d} windows  MPJPE {s['mpjpe_mm']:7.2f} mm  PA {s['pa_mpjpe_mm']:7.2f} mm  "
          f"yaw-aligned {s['yaw_aligned_mpjpe_mm']:7.2f} mm  global {s['global_mpjpe_mm']:7.2f} mm  "
          f"jitter {s['jitter_km_s3']:.3f} km/s3")


if __name__ == "__main__":
    sys.exit(main())
