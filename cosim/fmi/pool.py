"""FMUs and their instances kept for the next run of the same process (a sweep's worker).

A sweep runs the same two FMUs thousands of times in each worker.  Made anew
for every case, each run extracted both FMUs, read their model descriptions
twice, checked their binaries, loaded the libraries and instantiated them:
five times the cost of the case's steps.  A :class:`Pool` does each of
these once per worker:

* each distinct FMU (by the SHA-256 of its bytes) is extracted once into the
  pool's folder, its model description read and its binaries checked once
  (:func:`cosim.fmi.fmu.unpack`);
* an instance, once its run is over, is terminated and reset
  (``fmi2Reset``: as just instantiated) and kept, and the next run of the
  same FMU under the same instance name takes it instead of instantiating
  one.  An instance whose reset fails, or that returned ``fmi2Fatal``, is
  freed (or, after fmi2Fatal, abandoned) instead; the next run instantiates.

A reset instance gives the same results, bit for bit, as a fresh one
(``tests/test_fmi_pool.py``: every bundled scenario, a fall, a refused start
value, in any order).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from fmpy.model_description import ModelDescription

from cosim.errors import CosimError

from .fmu import Slave, Unpacked, unpack

__all__ = ["Pool"]


class Pool:
    """Extracted FMUs and idle instances of one process, in ``folder`` (which the caller removes).

    Parameters
    ----------
    folder : Path
        Where the FMUs are extracted (one sub-folder per distinct FMU).
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._unpacked: dict[str, Unpacked] = {}  # digest -> the copy
        self._digests: dict[tuple[str, int, int, int], str] = {}  # the file as it was hashed -> digest
        self._idle: dict[tuple[str, str], list[Slave]] = {}  # (digest, instance name) -> reset instances
        self.made = 0  # instances made (the others were reused)
        self.reused = 0

    def _digest(self, path: Path) -> str:
        """The SHA-256 of the file, hashed once while it stays the same file (inode, size, mtime)."""
        try:
            st = Path(path).stat()
        except OSError as err:
            msg = f"FMU file {path} not found ({err.strerror or err})"
            raise CosimError(msg) from None
        key = (str(path), st.st_ino, st.st_size, st.st_mtime_ns)
        digest = self._digests.get(key)
        if digest is None:
            with Path(path).open("rb") as f:
                digest = hashlib.file_digest(f, "sha256").hexdigest()
            self._digests[key] = digest
        return digest

    def unpacked(self, path: Path, instance_name: str) -> Unpacked:
        """The FMU ``path`` extracted, read and checked (once per distinct FMU)."""
        path = Path(path)
        if not path.is_file():
            msg = f"{instance_name}: FMU file {path} not found"
            raise CosimError(msg)
        digest = self._digest(path)
        found = self._unpacked.get(digest)
        if found is None:
            found = unpack(path, self.folder / digest[:16], instance_name, digest)
            self._unpacked[digest] = found
        return found

    def models(self, fmus: dict[str, Path]) -> dict[str, ModelDescription]:
        """Component -> model description, for :func:`cosim.engine.plan.prepare` (each read once)."""
        return {name: self.unpacked(path, name).model for name, path in fmus.items()}

    def take(self, path: Path, instance_name: str) -> Slave:
        """An instance of the FMU ``path`` named ``instance_name``: an idle one, else a new one."""
        unpacked = self.unpacked(path, instance_name)
        idle = self._idle.get((unpacked.digest, instance_name))
        if idle:
            self.reused += 1
            slave = idle.pop()
            slave.path = Path(path)
            return slave
        self.made += 1
        return Slave(unpacked, instance_name)

    def give(self, slave: Slave) -> None:
        """Take back an instance whose run is over (terminated or not): reset and kept, or freed.

        An instance of an FMU the pool did not extract is freed.
        """
        digest = slave.unpacked.digest
        if self._unpacked.get(digest) is not slave.unpacked or slave.fatal:
            slave.free()
            return
        try:
            slave.reset()
        except CosimError:
            slave.free()
            return
        self._idle.setdefault((digest, slave.name), []).append(slave)

    def close(self) -> None:
        """Free every idle instance."""
        for idle in self._idle.values():
            for slave in idle:
                slave.free()
        self._idle.clear()
