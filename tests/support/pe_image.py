"""Reads the export and import tables of a Windows PE32+ DLL (the FMU's win64 binary) in Python."""

from __future__ import annotations

import dataclasses
import struct
from pathlib import Path

__all__ = ["MACHINE_AMD64", "PeImage", "PeFormatError", "read_pe"]

MACHINE_AMD64 = 0x8664
_PE32_PLUS = 0x20B
_IMAGE_FILE_DLL = 0x2000
_EXPORT, _IMPORT = 0, 1


class PeFormatError(ValueError):
    """The file is not a well-formed PE32+ image."""


@dataclasses.dataclass(frozen=True)
class PeImage:
    """What the tests check of a DLL: machine, DLL flag, exported names, imported DLLs.

    Attributes
    ----------
    machine : int
        COFF machine type (0x8664 for x86-64).
    is_dll : bool
    exports : tuple of str
        Exported names, in the table's (sorted) order.
    unnamed_exports : int
        Exports reachable only by ordinal.
    imports : tuple of str
        Names of the DLLs the image imports from.
    """

    machine: int
    is_dll: bool
    exports: tuple[str, ...]
    unnamed_exports: int
    imports: tuple[str, ...]


class _Reader:
    def __init__(self, data: bytes):
        self.data = data
        self.sections: list[tuple[int, int, int]] = []  # (rva, size, file offset)

    def unpack(self, fmt: str, offset: int) -> tuple:
        size = struct.calcsize(fmt)
        if offset < 0 or offset + size > len(self.data):
            raise PeFormatError(f"read of {size} bytes at {offset:#x} beyond the file")
        return struct.unpack_from(fmt, self.data, offset)

    def offset(self, rva: int) -> int:
        for start, size, raw in self.sections:
            if start <= rva < start + size:
                return raw + rva - start
        raise PeFormatError(f"RVA {rva:#x} is in no section")

    def c_string(self, rva: int) -> str:
        start = self.offset(rva)
        end = self.data.find(b"\0", start)
        if end < 0:
            raise PeFormatError(f"unterminated string at RVA {rva:#x}")
        return self.data[start:end].decode("ascii")


def _headers(r: _Reader) -> tuple[int, int, list[tuple[int, int]]]:
    if r.data[:2] != b"MZ":
        raise PeFormatError("no MZ signature")
    (pe,) = r.unpack("<I", 0x3C)
    if r.data[pe:pe + 4] != b"PE\0\0":
        raise PeFormatError("no PE signature")
    machine, n_sections, _, _, _, opt_size, flags = r.unpack("<HHIIIHH", pe + 4)
    opt = pe + 24
    (magic,) = r.unpack("<H", opt)
    if magic != _PE32_PLUS:
        raise PeFormatError(f"optional header magic {magic:#x} is not PE32+")
    (n_dirs,) = r.unpack("<I", opt + 108)
    dirs = [r.unpack("<II", opt + 112 + 8 * i) for i in range(min(n_dirs, 16))]
    for i in range(n_sections):
        _, vsize, rva, raw_size, raw = r.unpack("<8sIIII", opt + opt_size + 40 * i)
        r.sections.append((rva, max(vsize, raw_size), raw))
    return machine, flags, dirs


def _exports(r: _Reader, rva: int) -> tuple[tuple[str, ...], int]:
    if rva == 0:
        return (), 0
    fields = r.unpack("<IIHHIIIIIII", r.offset(rva))
    n_functions, n_names, names_rva = fields[6], fields[7], fields[9]
    names = tuple(r.c_string(r.unpack("<I", r.offset(names_rva) + 4 * i)[0])
                  for i in range(n_names))
    return names, n_functions - n_names


def _imports(r: _Reader, rva: int) -> tuple[str, ...]:
    dlls = []
    at = r.offset(rva) if rva else None
    while at is not None:
        lookup, _, _, name_rva, thunks = r.unpack("<IIIII", at)
        if lookup == name_rva == thunks == 0:
            break
        dlls.append(r.c_string(name_rva))
        at += 20
    return tuple(dlls)


def read_pe(path: str | Path) -> PeImage:
    """Parse the PE32+ headers, export directory and import descriptors of ``path``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    PeImage

    Raises
    ------
    PeFormatError
        If the file is not a PE32+ image or a table points outside it.
    """
    r = _Reader(Path(path).read_bytes())
    machine, flags, dirs = _headers(r)
    exports, unnamed = _exports(r, dirs[_EXPORT][0] if len(dirs) > _EXPORT else 0)
    imports = _imports(r, dirs[_IMPORT][0] if len(dirs) > _IMPORT else 0)
    return PeImage(machine=machine, is_dll=bool(flags & _IMAGE_FILE_DLL), exports=exports,
                   unnamed_exports=unnamed, imports=imports)

