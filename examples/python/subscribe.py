#!/usr/bin/env python3
"""Subscribe to a running ego4o daemon and print its poses (docs/PROTOCOL.md, docs/DAEMON.md).

Needs pyzmq and protobuf (Debian: python3-zmq, python3-protobuf) and the generated module
ego4o_pb2.py, which the build writes to <build>/python (protoc --python_out; never committed):

    ego4o serve --config configs/test-serve.yaml &
    python3 examples/python/subscribe.py --endpoint tcp://127.0.0.1:5731 --proto-dir build/python --count 90

Exit status: 0 when --count poses arrived (or --count 0 and a clean stop), 1 otherwise.
"""
import argparse
import os
import sys
import time

import zmq

LOCATIONS = ["H", "LW", "RW", "LP", "RP"]  # bit i of a sensor mask (docs/PROTOCOL.md "Units and frames")
JOINTS = {"head": 15, "lwrist": 20, "rwrist": 21, "lfoot": 10, "rfoot": 11}  # SMPL joint indices


def import_pb2(proto_dir):
    """Imports ego4o_pb2 from --proto-dir, $EGO4O_PROTO_PY, or build*/python next to this repository."""
    here = os.path.dirname(os.path.abspath(__file__))
    repo = os.path.dirname(os.path.dirname(here))
    candidates = [proto_dir, os.environ.get("EGO4O_PROTO_PY")]
    candidates += [os.path.join(repo, d, "python") for d in sorted(os.listdir(repo)) if d.startswith("build")]
    for d in candidates:
        if d and os.path.exists(os.path.join(d, "ego4o_pb2.py")):
            sys.path.insert(0, d)
            import ego4o_pb2  # noqa: E402  (generated at build time)
            return ego4o_pb2
    sys.exit("ego4o_pb2.py not found: build the project (target ego4o_python_proto) or pass --proto-dir")


def mask_text(mask):
    names = [c for i, c in enumerate(LOCATIONS) if mask & (1 << i)]
    return ",".join(names) if names else "-"


def joint(pose, j):
    p = pose.joint_positions_m
    if len(p) < 3 * (j + 1):
        return "(-)"
    return "({:+.3f},{:+.3f},{:+.3f})".format(p[3 * j], p[3 * j + 1], p[3 * j + 2])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--endpoint", default="tcp://127.0.0.1:5555", help="the daemon's publish endpoint")
    ap.add_argument("--count", type=int, default=0, help="stop after this many poses (0: until Ctrl-C)")
    ap.add_argument("--timeout-s", type=float, default=10.0, help="give up after this long without a message")
    ap.add_argument("--proto-dir", default=None, help="folder holding the generated ego4o_pb2.py")
    ap.add_argument("--quiet", action="store_true", help="print only the summary")
    args = ap.parse_args()
    pb = import_pb2(args.proto_dir)

    ctx = zmq.Context()
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt(zmq.LINGER, 0)
    sub.setsockopt(zmq.RCVHWM, 100000)
    sub.setsockopt(zmq.SUBSCRIBE, b"pose")   # topics match by prefix; no topic is a prefix of another
    sub.setsockopt(zmq.SUBSCRIBE, b"event")
    sub.connect(args.endpoint)
    poller = zmq.Poller()
    poller.register(sub, zmq.POLLIN)

    poses = lost = skipped = 0
    last_seq = last_frame = None
    last_msg = time.monotonic()
    try:
        while args.count == 0 or poses < args.count:
            if not poller.poll(100):
                if time.monotonic() - last_msg > args.timeout_s:
                    print("no message for {} s".format(args.timeout_s), file=sys.stderr)
                    break
                continue
            frames = sub.recv_multipart()
            last_msg = time.monotonic()
            if len(frames) < 2:
                continue  # not a daemon message
            topic, payload = frames[0], frames[1]
            if topic == b"pose":
                p = pb.Pose.FromString(payload)
                if last_seq is not None and p.seq != last_seq + 1:
                    lost += max(0, p.seq - last_seq - 1)  # a gap: slow join, HWM or queue drop, or a restart
                elif last_frame is not None and p.frame_index > last_frame + 1:
                    skipped += p.frame_index - last_frame - 1  # never computed: the model fell behind
                last_seq, last_frame = p.seq, p.frame_index
                poses += 1
                if not args.quiet:
                    r = p.root_translation_m
                    print("pose seq={} t={:.3f}s frame={} active={} root=({:+.3f},{:+.3f},{:+.3f}) {}".format(
                        p.seq, p.t_ns * 1e-9, p.frame_index, mask_text(p.active_sensors), r.x, r.y, r.z,
                        " ".join("{}={}".format(k, joint(p, j)) for k, j in JOINTS.items())))
            elif topic == b"event":
                e = pb.Event.FromString(payload)
                if not args.quiet:
                    try:
                        kind = pb.EventKind.Name(e.kind)
                    except ValueError:  # a newer daemon's event kind
                        kind = str(e.kind)
                    print("event seq={} {} {}".format(e.seq, kind, e.message))
    except KeyboardInterrupt:
        pass
    finally:
        sub.close()
        ctx.term()
    print("received {} poses, {} lost, {} frames not computed".format(poses, lost, skipped))
    return 0 if (args.count == 0 or poses >= args.count) else 1


if __name__ == "__main__":
    sys.exit(main())
