"""The core meshes built for rendering, kept between renders and frames.

Building a core Mesh (reading the file, building the adjacency) is the expensive part of a
render; the camera, the transfer function and the object's transform do not enter it. An
entry is keyed on what does: the resolved file (the frame's file of a sequence, so the frame
is in the key exactly when it changes the data), its modification time, the field and its
association, and the reader's options. After each render only the entries it used are kept,
so an animation of a sequence holds one frame's mesh, not all of them. (The viewport preview
and a final render may interleave; the worst that does is rebuild a mesh one of them dropped.)
"""

import dataclasses

from ..volume_data import MeanChord, finite_range, positive_range


@dataclasses.dataclass
class CachedMesh:
    mesh: object  # cellcast_core.Mesh
    scalar_range: tuple  # finite (min, max) of the field, for the automatic range; None: no field
    positive_range: tuple  # the same of its positive values (None: none), on a logarithmic scale
    mean_chord: MeanChord  # the volume's, in object space, for the relative density

    @property
    def uniform(self):
        """Whether the mesh has no field: a uniform medium (see transfer_functions.colour_mapping)."""
        return self.scalar_range is None


class MeshCache:
    def __init__(self):
        self._entries = {}
        self._failures = {}  # key -> why its build failed, while the renders still ask for it
        self._used = set()
        self.builds = 0  # meshes built since creation; tests check that re-renders reuse them

    def get(self, key, build, failure_key=None):
        """The entry for `key`, made by `build()` -> (mesh, scalars or None, VolumeData) when missing.
        A build that raises is remembered (failure) under `failure_key` (default `key`: a culled
        build's is its whole mesh's, the one a panel asks about) and raises again."""
        failure_key = key if failure_key is None else failure_key
        self._used.add(key)
        entry = self._entries.get(key)
        if entry is None:
            try:
                mesh, scalars, volume = build()
            except Exception as error:
                self._failures[failure_key] = str(error)
                self._used.add(failure_key)
                raise
            self._failures.pop(failure_key, None)
            ranges = (finite_range(scalars), positive_range(scalars)) if scalars is not None else (None, None)
            entry = CachedMesh(mesh, *ranges, MeanChord.of(volume))
            self._entries[key] = entry
            self.builds += 1
        return entry

    def failure(self, key):
        """Why the last build of `key` failed (the error's message), or None: what a panel
        shows of a volume the render could not build."""
        return self._failures.get(key)

    def share(self, key, entry):
        """Keeps `entry` under `key` as well, as used by this render (a culled build that kept
        every cell is the whole mesh)."""
        self._used.add(key)
        self._entries.setdefault(key, entry)

    def peek(self, key):
        """The entry for `key` if one is built, else None; builds nothing and keeps no entry
        alive (for what shows a loaded mesh, not for renders)."""
        return self._entries.get(key)

    def begin_render(self):
        self._used = set()

    def end_render(self):
        for key in set(self._entries) - self._used:
            self._entries.pop(key, None)
        for key in set(self._failures) - self._used:
            self._failures.pop(key, None)

    def clear(self):
        self._entries.clear()
        self._failures.clear()
        self._used = set()


mesh_cache = MeshCache()
