"""Digest of the RX200's FK and IK numbers on a fixed grid (run with the code under test on sys.path)."""
import hashlib
import json

import numpy as np

from armbt import kinematics as K
from armbt.model import ArmModel


def digests():
    m = ArmModel.rx200()
    lo, hi = m.joint_limits[:, 0], m.joint_limits[:, 1]
    Q = np.random.default_rng(2026).uniform(lo, hi, size=(400, 5))
    fk = np.stack([K.fk(m, q) for q in Q])
    fkb = K.fk_batch(m, Q)
    P = fkb[:, :3, 3].copy()
    P[:40] *= 1.8  # some out of reach
    rows = []
    for i, p in enumerate(P):
        for kw in ({}, {"block_yaw": 0.3 - 0.002 * i}, {"roll": 0.5}, {"psis": [-1.2, 0.2, 2.5]}):
            s = K.ik(m, p, **kw)
            rows.append(np.concatenate([s.q.ravel(), s.reachable, s.within_limits]))
    ikb = K.ik_batch(m, P, block_yaw=0.25)

    def h(*arrays):
        return hashlib.sha256(b"".join(np.ascontiguousarray(a, dtype=float).tobytes() for a in arrays)).hexdigest()

    return {"fk": h(fk), "fk_batch": h(fkb), "ik": h(*rows),
            "ik_batch": h(ikb.q, ikb.reachable, ikb.within_limits)}

if __name__ == "__main__":  # print the digests of the code on sys.path
    print(json.dumps(digests(), indent=1))
