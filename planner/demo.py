"""What `make demo` runs: build the model if needed and show Scenario A's start kinematics."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .model import load_model

__all__ = ["run_demo"]


def run_demo(repo: Path, seed: int = 1) -> int:
    model = load_model(repo / "params/robots/cbk_pan_planar_3dof.toml")
    r = model.robot
    print(f"robot {r.name}: {r.n} joints, total mass {r.total_mass:.1f} kg, model {model.model_hash[:12]}")
    q0 = np.radians([96.2, -136.2, -20.0])
    com = model.system_com(0.0, q0)
    tip = model.tip_pose(0.0, q0, com)
    print(f"scenario A start: tip ({tip[0]:.3f}, {tip[1]:.3f}) m at {math.degrees(tip[2]):.1f} deg; "
          f"system CoM ({com[0]:.4f}, {com[1]:.4f}) m")
    return 0
