"""Checkpoints of a scene's stepped state, to go back to when a run goes unstable, and the
record of the chunks run since one (Simulation.cycle replays them).  Works on a Scene alone:
what lives beside it (the fluid's work array) is handed in and given back by the caller."""
from __future__ import annotations

import numpy as np

from .cycle_prep import save_state


class Checkpoint:
    """A copy of everything a step changes.  The arrays are copied by one compiled call into
    a flat buffer that the caller keeps from chunk to chunk (``take``'s ``buffer``); the
    checkpoint holds the arrays it copied too, for their shapes (a list rebuild replaces the
    pair arrays, never resizes them), and the list, which a step never changes."""
    __slots__ = ("buffer", "arrays", "lists", "scalars", "walls", "extra")

    @staticmethod
    def stepped(scene):
        s, c, cell = scene.spheres, scene.contacts, scene.cell
        return (s.position, s.velocity, s.angular_velocity, s.rotation, s.force, s.moment,
                c.history, c.drift, cell.lengths, cell.strain_rate, scene.stress)

    @classmethod
    def take(cls, scene, buffer, extra=None):
        """The checkpoint of ``scene`` now, in ``buffer`` (or a new one, when it is None or
        too small: ``checkpoint.buffer`` then is the one to keep).  ``extra``: the caller's own
        state to keep with it (a copy), given back by restore."""
        arrays = cls.stepped(scene)
        if buffer is None or save_state(buffer, *arrays) > buffer.shape[0]:
            need = sum(a.size for a in arrays)
            buffer = np.empty(need + need // 4)   # room for a longer pair list after a rebuild
            save_state(buffer, *arrays)
        cp = cls.__new__(cls)
        c, w = scene.contacts, scene.walls
        cp.buffer, cp.arrays, cp.extra = buffer, arrays, extra
        cp.lists = (c.start, c.first, c.second, c.skin)
        cp.scalars = (c.strain_since_build, scene.cell.shear_step, scene.time, scene.cycle)
        # the walls' servo steps along with the spheres
        cp.walls = (w.position.copy(), w.velocity.copy(), w.stress.copy()) if w.on else None
        return cp

    def restore(self, scene):
        """Put ``scene`` back as it was; returns the caller's ``extra``."""
        s, c, cell = scene.spheres, scene.contacts, scene.cell
        c.strain_since_build, cell.shear_step, scene.time, scene.cycle = self.scalars
        if self.walls is not None:
            w = scene.walls
            w.position[:], w.velocity[:], w.stress[:] = self.walls
        saved, at = [], 0
        for a in self.arrays:
            saved.append(self.buffer[at:at + a.size].reshape(a.shape).copy())
            at += a.size
        (s.position, s.velocity, s.angular_velocity, s.rotation, s.force, s.moment,
         c.history, c.drift, lengths, rates, stress) = saved
        c.start, c.first, c.second, c.skin = self.lists
        c.valid = True
        cell.lengths[:] = lengths
        cell.strain_rate[:] = rates
        scene.stress[:] = stress
        return self.extra


class Recovery:
    """A checkpoint and the chunks run since: an unstable chunk goes back to the checkpoint
    and runs those chunks again, so a checkpoint need not be copied before every chunk (or
    every `c 1`), only every REPLAY_STEPS steps (Simulation.cycle)."""
    __slots__ = ("checkpoint", "scene", "cycle", "at", "log")

    def __init__(self, checkpoint, scene):
        self.checkpoint, self.scene = checkpoint, scene
        self.cycle = self.at = scene.cycle
        self.log = []
