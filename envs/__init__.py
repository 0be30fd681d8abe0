"""Gymnasium environments of the ThroughContact robots (MuJoCo).

``import envs`` registers the three ids below; ``gymnasium.make("envs:PlanarHopper-v0")``
imports this package by itself. ``envs`` imports neither ``trajopt`` nor ``validate``.
"""
from __future__ import annotations

from gymnasium.envs.registration import register, registry

from envs.contact_variants import SIM_CONTACTS

#: robot name → env id
ENV_IDS = {
    "planar_hopper": "PlanarHopper-v0",
    "hopper3d": "Hopper3D-v0",
    "biped": "PointFootBiped-v0",
}
_ENTRY_POINTS = {
    "PlanarHopper-v0": "envs.planar_hopper:PlanarHopperEnv",
    "Hopper3D-v0": "envs.hopper3d:Hopper3DEnv",
    "PointFootBiped-v0": "envs.biped:PointFootBipedEnv",
}
#: Episode length of the registrations: 500 steps of 0.01 s = 5 s.
MAX_EPISODE_STEPS = 500

for _id, _entry in _ENTRY_POINTS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry, max_episode_steps=MAX_EPISODE_STEPS)

__all__ = ["ENV_IDS", "MAX_EPISODE_STEPS", "SIM_CONTACTS"]
