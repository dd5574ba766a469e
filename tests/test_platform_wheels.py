"""The core's wheel for every platform the manifest claims, checked without running it.

Only Linux x64 is run by the tests (tests/blender/ installs the Linux zip into real Blender);
the Windows and macOS wheels are cross-built here (tools/build_wheels.sh) and checked as
files: the wheel's tags, the binary's format and CPU, that it exports `PyInit_cellcast_core`
and that it needs nothing but the platform's system libraries (and `python3.dll`, the stable
ABI's DLL that Blender ships). The headers are read with the standard library.

Also here: the third-party wheels bundled with the readers serve every platform and every
Python line the manifest's compiled wheels name (meshio and rich, pure Python, one file for all; h5py, compiled, one wheel per
platform and line, checked like the core), and the readers never load the libraries left out
of the zip.
"""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from fixtures.cgns_files import write_tets_and_hexes
from fixtures.volume_files import write_cube

REPO = Path(__file__).resolve().parents[1]
MANIFEST = tomllib.loads((REPO / "blender_manifest.toml").read_text())
INIT = "PyInit_cellcast_core"

# Blender platform -> (wheel platform tag, binary format, CPU).
PLATFORMS = {
    "linux-x64": ("manylinux_2_28_x86_64", "elf", "x86_64"),
    "linux-arm64": ("manylinux_2_28_aarch64", "elf", "aarch64"),
    "windows-x64": ("win_amd64", "pe", "x86_64"),
    "macos-arm64": ("macosx_11_0_arm64", "macho", "arm64"),
    "macos-x64": ("macosx_10_12_x86_64", "macho", "x86_64"),
}

# What a module may need at run time: the platform's own libraries. Linux: the manylinux_2_28
# policy's list (libgcc_s is part of every glibc system) minus libstdc++, which the core must
# not need. Windows: the system DLLs (the UCRT's api-ms-win-crt-* forwarders included) and the
# stable ABI's python3.dll; no MinGW runtime (libgcc_s_seh, libwinpthread, libstdc++).
# macOS: libSystem, libiconv/libcharset (in every macOS's /usr/lib; Rust's std links them) and
# Apple's frameworks only; Python's symbols are looked up at load time, never linked.
LINUX_SYSTEM = {
    "libc.so.6",
    "libm.so.6",
    "libpthread.so.0",
    "libdl.so.2",
    "librt.so.1",
    "libgcc_s.so.1",
    "ld-linux-x86-64.so.2",
    "ld-linux-aarch64.so.1",
}
WINDOWS_SYSTEM = {
    "kernel32.dll",
    "ntdll.dll",
    "advapi32.dll",
    "bcrypt.dll",
    "bcryptprimitives.dll",
    "ws2_32.dll",
    "userenv.dll",
    "msvcrt.dll",
    "ucrtbase.dll",
    "synchronization.dll",
    "api-ms-win-core-synch-l1-2-0.dll",
    "python3.dll",
}
MACOS_SYSTEM = {
    "/usr/lib/libSystem.B.dylib",
    "/usr/lib/libiconv.2.dylib",
    "/usr/lib/libcharset.1.dylib",
    "/usr/lib/libresolv.9.dylib",
}


def core_wheel(platform: str) -> Path:
    tag = PLATFORMS[platform][0]
    listed = [w for w in MANIFEST["wheels"] if Path(w).name.startswith("cellcast_core-") and w.endswith(f"-{tag}.whl")]
    assert len(listed) == 1, f"blender_manifest.toml lists one core wheel for {platform} ({tag}): {listed}"
    path = REPO / listed[0]
    if not path.is_file():
        pytest.fail(f"{path.name} is not built; run tools/setup.sh (it runs tools/build_wheels.sh)")
    return path


def wheel_tags(name: str) -> tuple[str, str, str]:
    python, abi, platform = name[: -len(".whl")].split("-")[-3:]
    return python, abi, platform


def extension_module(wheel: Path) -> tuple[str, bytes]:
    with zipfile.ZipFile(wheel) as z:
        modules = [n for n in z.namelist() if re.fullmatch(r"cellcast_core/cellcast_core[^/]*\.(so|pyd)", n)]
        assert len(modules) == 1, z.namelist()
        return modules[0], z.read(modules[0])


# --- ELF -------------------------------------------------------------------------------------


def read_elf(data: bytes) -> dict:
    assert data[:4] == b"\x7fELF", "not ELF"
    assert data[4] == 2 and data[5] == 1, "not 64-bit little-endian ELF"
    e_type, e_machine = struct.unpack_from("<HH", data, 16)
    (e_shoff,) = struct.unpack_from("<Q", data, 0x28)
    e_shentsize, e_shnum, e_shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, e_shoff + i * e_shentsize) for i in range(e_shnum)]

    def string(section, offset):
        start = sections[section][4] + offset
        return data[start : data.index(b"\0", start)].decode()

    exports, needed = set(), []
    for name, kind, _flags, _addr, offset, size, link, _info, _align, entsize in sections:
        if kind == 11:  # SHT_DYNSYM
            for i in range(size // entsize):
                st_name, st_info, _other, st_shndx = struct.unpack_from("<IBBH", data, offset + i * entsize)
                if st_shndx != 0 and st_info >> 4 in (1, 2) and st_info & 0xF == 2:  # defined GLOBAL/WEAK FUNC
                    exports.add(string(link, st_name))
        elif kind == 6:  # SHT_DYNAMIC
            for i in range(size // entsize):
                tag, value = struct.unpack_from("<qQ", data, offset + i * entsize)
                if tag == 1:  # DT_NEEDED
                    needed.append(string(link, value))
    machine = {0x3E: "x86_64", 0xB7: "aarch64"}.get(e_machine, hex(e_machine))
    return {"format": "elf", "cpu": machine, "shared": e_type == 3, "exports": exports, "imports": needed}


# --- PE --------------------------------------------------------------------------------------


def read_pe(data: bytes) -> dict:
    assert data[:2] == b"MZ", "not PE (no MZ header)"
    (pe,) = struct.unpack_from("<I", data, 0x3C)
    assert data[pe : pe + 4] == b"PE\0\0", "not PE"
    machine, nsections, _time, _symtab, _nsyms, opt_size, characteristics = struct.unpack_from("<HHIIIHH", data, pe + 4)
    opt = pe + 24
    (magic,) = struct.unpack_from("<H", data, opt)
    assert magic == 0x20B, "not PE32+"
    (ndirs,) = struct.unpack_from("<I", data, opt + 108)
    dirs = [struct.unpack_from("<II", data, opt + 112 + 8 * i) for i in range(ndirs)]
    sections = [struct.unpack_from("<8sIIII", data, opt + opt_size + 40 * i) for i in range(nsections)]

    def offset(rva):
        for _name, vsize, vaddr, raw_size, raw_ptr in sections:
            if vaddr <= rva < vaddr + max(vsize, raw_size):
                return raw_ptr + rva - vaddr
        raise ValueError(f"RVA {rva:#x} in no section")

    def cstring(rva):
        start = offset(rva)
        return data[start : data.index(b"\0", start)].decode()

    exports = set()
    export_rva, export_size = dirs[0]
    if export_size:
        base = offset(export_rva)
        nnames, _functions, names_rva = (
            struct.unpack_from("<I", data, base + 24)[0],
            None,
            struct.unpack_from("<I", data, base + 32)[0],
        )
        names = offset(names_rva)
        exports = {cstring(struct.unpack_from("<I", data, names + 4 * i)[0]) for i in range(nnames)}

    imports = []
    for index, stride, name_at in ((1, 20, 12), (13, 32, 4)):  # import table, delay-load import table
        if index >= len(dirs) or not dirs[index][1]:
            continue
        at = offset(dirs[index][0])
        while any(struct.unpack_from(f"<{stride // 4}I", data, at)):
            imports.append(cstring(struct.unpack_from("<I", data, at + name_at)[0]))
            at += stride
    cpu = {0x8664: "x86_64", 0xAA64: "arm64"}.get(machine, hex(machine))
    return {
        "format": "pe",
        "cpu": cpu,
        "shared": bool(characteristics & 0x2000),
        "exports": exports,
        "imports": imports,
    }


# --- Mach-O ----------------------------------------------------------------------------------


def read_macho(data: bytes) -> dict:
    magic, cputype, _sub, filetype, ncmds, _size, _flags = struct.unpack_from("<IiiIIII", data, 0)
    assert magic == 0xFEEDFACF, f"not a thin 64-bit little-endian Mach-O (magic {magic:#x})"
    at = 32
    imports, exports, signed = [], set(), False
    for _ in range(ncmds):
        cmd, cmdsize = struct.unpack_from("<II", data, at)
        signed |= cmd == 0x1D  # LC_CODE_SIGNATURE
        if cmd in (0xC, 0x80000018, 0x8000001F, 0x80000023):  # LC_LOAD_DYLIB, _WEAK_, REEXPORT_, LAZY_LOAD_
            (name_offset,) = struct.unpack_from("<I", data, at + 8)
            raw = data[at + name_offset : at + cmdsize]
            imports.append(raw[: raw.index(b"\0")].decode())
        elif cmd == 0x2:  # LC_SYMTAB
            symoff, nsyms, stroff, _strsize = struct.unpack_from("<IIII", data, at + 8)
            for i in range(nsyms):
                n_strx, n_type, _sect, _desc, _value = struct.unpack_from("<IBBHQ", data, symoff + 16 * i)
                if n_type & 0x01 and n_type & 0x0E == 0x0E and not n_type & 0xE0:  # N_EXT, N_SECT, not a stab
                    start = stroff + n_strx
                    exports.add(data[start : data.index(b"\0", start)].decode().removeprefix("_"))
        at += cmdsize
    cpu = {0x01000007: "x86_64", 0x0100000C: "arm64"}.get(cputype, hex(cputype))
    return {
        "format": "macho",
        "cpu": cpu,
        "shared": filetype in (6, 8),
        "exports": exports,
        "imports": imports,
        "signed": signed,
    }


READERS = {"elf": read_elf, "pe": read_pe, "macho": read_macho}


def system_library(platform: str, library: str) -> bool:
    if platform.startswith("linux"):
        return library in LINUX_SYSTEM
    if platform.startswith("windows"):
        lower = library.lower()
        return lower in WINDOWS_SYSTEM or lower.startswith("api-ms-win-crt-")
    return library in MACOS_SYSTEM or library.startswith("/System/Library/Frameworks/")


# --- Tests -----------------------------------------------------------------------------------


def test_manifest_claims_the_platforms_built_here():
    assert set(MANIFEST["platforms"]) == set(PLATFORMS)
    cores = [w for w in MANIFEST["wheels"] if Path(w).name.startswith("cellcast_core-")]
    assert len(cores) == len(PLATFORMS), "one core wheel per platform"


@pytest.mark.parametrize("platform", PLATFORMS)
def test_core_wheel_tags(platform):
    wheel = core_wheel(platform)
    assert wheel_tags(wheel.name) == ("cp311", "abi3", PLATFORMS[platform][0])
    with zipfile.ZipFile(wheel) as z:
        wheel_file = next(n for n in z.namelist() if n.endswith(".dist-info/WHEEL"))
        text = z.read(wheel_file).decode()
    assert f"Tag: cp311-abi3-{PLATFORMS[platform][0]}" in text, text
    assert "Root-Is-Purelib: false" in text


@pytest.mark.parametrize("platform", PLATFORMS)
def test_core_binary_format_exports_and_imports(platform):
    _tag, form, cpu = PLATFORMS[platform]
    name, data = extension_module(core_wheel(platform))
    assert name.endswith(".pyd" if form == "pe" else ".so"), name
    if form == "pe":
        assert name == "cellcast_core/cellcast_core.pyd", "the stable ABI's name, found by every Python 3.11+"
    else:
        assert name == "cellcast_core/cellcast_core.abi3.so", name
    binary = READERS[form](data)
    assert (binary["format"], binary["cpu"]) == (form, cpu)
    assert binary["shared"], "a shared library (DLL, dylib/bundle, ET_DYN)"
    assert INIT in binary["exports"], f"{INIT} not exported ({len(binary['exports'])} exports)"
    foreign = [lib for lib in binary["imports"] if not system_library(platform, lib)]
    assert not foreign, f"{platform}: libraries to ship beside the core: {foreign} (all: {binary['imports']})"
    if platform == "macos-arm64":
        assert binary["signed"], "Apple silicon loads only signed code: the linker's ad-hoc signature is missing"
    if form == "pe":
        assert "python3.dll" in [lib.lower() for lib in binary["imports"]], "the stable ABI's DLL, not python3xx.dll"
    assert not any(re.search(r"python3\.?\d+|libpython", lib, re.I) for lib in binary["imports"]), binary["imports"]


def resolved(platform: str, line: str) -> set[str]:
    """The third-party wheels tools/build_wheels.sh resolved for a platform and Python line."""
    stamp = REPO / "wheels" / ".resolved" / f"{platform}-py{line}.txt"
    assert stamp.is_file(), f"tools/build_wheels.sh did not resolve the wheels for {platform}, Python {line}"
    return set(stamp.read_text().split())


THIRD_PARTY = [Path(w).name for w in MANIFEST["wheels"] if not Path(w).name.startswith("cellcast_core-")]
PURE_PYTHON = [name for name in THIRD_PARTY if not name.startswith("h5py-")]
# The Python lines the manifest bundles h5py for (tools/build_wheels.sh's PYTHON_LINES; that they
# cover every tested Blender's Python is tests/blender/test_install.py's check).
PYTHON_LINES = sorted({f"3.{wheel_tags(name)[0][3:]}" for name in THIRD_PARTY if name.startswith("h5py-")})


def test_pure_python_wheels_serve_every_platform_and_python_line():
    """meshio and rich are pure Python (py3-none-any): the same file serves each platform and
    every Python line; tools/build_wheels.sh resolves each one with pip for every (platform,
    Python) pair, so a platform that needed another file would show here."""
    assert {name.split("-")[0] for name in THIRD_PARTY} == {"meshio", "rich", "h5py"}, THIRD_PARTY
    for name in PURE_PYTHON:
        assert (REPO / "wheels" / name).is_file(), name
        python, abi, plat = wheel_tags(name)
        assert abi == "none" and plat == "any" and python in ("py3", "py2.py3"), name
    for platform in MANIFEST["platforms"]:
        for line in PYTHON_LINES:
            assert set(PURE_PYTHON) <= resolved(platform, line), (platform, line)


# h5py wheel platform tags per Blender platform (Blender matches the CPU, not the OS version).
H5PY_PLATFORM_TAGS = {
    "linux-x64": r"manylinux_2_\d+_x86_64",
    "linux-arm64": r"manylinux_2_\d+_aarch64",
    "windows-x64": r"win_amd64",
    "macos-arm64": r"macosx_1[1-9]_0_arm64",
    "macos-x64": r"macosx_10_\d+_x86_64|macosx_1[1-9]_0_x86_64",
}
# Beside the system's libraries, what h5py's modules may need: Windows' Python DLL of their
# line and the MSVC runtime (Blender ships both beside its Python), and the libraries the wheel
# carries (libhdf5 and zlib, in h5py.libs/, h5py/.dylibs/ or h5py/).
BESIDE_BLENDERS_PYTHON = {"vcruntime140.dll", "vcruntime140_1.dll", "msvcp140.dll"}


@pytest.mark.parametrize("line", PYTHON_LINES)
@pytest.mark.parametrize("platform", PLATFORMS)
def test_h5py_wheel_for_each_platform_and_python_line(platform, line):
    """One h5py wheel per (platform, Python line), listed in the manifest: its tags say so,
    its modules are the platform's binaries for the line's Python, and they need nothing the
    wheel does not carry but the platform's own libraries."""
    h5py_wheels = [name for name in resolved(platform, line) if name.startswith("h5py-")]
    assert len(h5py_wheels) == 1, (platform, line, h5py_wheels)
    name = h5py_wheels[0]
    assert name in THIRD_PARTY, f"{name} is not in blender_manifest.toml's wheels"
    cp = "cp" + line.replace(".", "")
    python, abi, plat = wheel_tags(name)
    assert (python, abi) == (cp, cp) and re.fullmatch(H5PY_PLATFORM_TAGS[platform], plat), name
    _tag, form, cpu = PLATFORMS[platform]
    with zipfile.ZipFile(REPO / "wheels" / name) as z:
        names = z.namelist()
        modules = [n for n in names if re.fullmatch(rf"h5py/\w+\.(cpython-{cp[2:]}-[^/]+\.so|{cp}-win_amd64\.pyd)", n)]
        binaries = {module: READERS[form](z.read(module)) for module in modules}
    assert len(modules) >= 20, f"h5py's compiled modules: {modules}"
    carried = {Path(n).name.lower() for n in names}
    for module, binary in binaries.items():
        assert (binary["format"], binary["cpu"]) == (form, cpu), module
        assert binary["shared"] and f"PyInit_{Path(module).name.split('.')[0]}" in binary["exports"], module
        needed = [
            lib
            for lib in binary["imports"]
            if not system_library(platform, lib)
            and Path(lib).name.lower() not in carried | BESIDE_BLENDERS_PYTHON | {f"python{cp[2:]}.dll"}
        ]
        assert not needed, f"{module} needs {needed} (all: {binary['imports']})"


# Run with the extracted wheels on PYTHONPATH, ahead of this environment's packages.
READ_WITHOUT_THE_LEFT_OUT = r"""
import importlib.abc, os, sys
site = os.environ["PYTHONPATH"]
LEFT_OUT = {"pygments", "markdown_it", "mdurl"}
class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in LEFT_OUT:
            raise ImportError(f"{name} is not in the extension zip")
sys.meta_path.insert(0, Refuse())
import meshio, rich
assert meshio.__file__.startswith(site) and rich.__file__.startswith(site)
import h5py
assert h5py.__file__.startswith(site), h5py.__file__
from volume_data.readers import read_volume
meshio._common.warn("a warning goes through rich")
print(read_volume(sys.argv[1]).n_cells, read_volume(sys.argv[2]).n_cells)
"""


def test_readers_never_load_what_the_zip_leaves_out(tmp_path):
    """meshio imports rich (its warnings print through rich.console) and nothing else of rich's
    dependencies: pygments, markdown-it-py and mdurl are not bundled. The bundled h5py (this
    machine's: Linux x64, Python 3.11) reads CGNS without anything else installed."""
    site = tmp_path / "site"
    for wheel in resolved("linux-x64", "3.11"):
        zipfile.ZipFile(REPO / "wheels" / wheel).extractall(site)
    cube = write_cube(tmp_path / "cube.vtu")
    cgns = tmp_path / "tets_and_hexes.cgns"
    write_tets_and_hexes(cgns)
    done = subprocess.run(
        [sys.executable, "-c", READ_WITHOUT_THE_LEFT_OUT, str(cube), str(cgns)],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(site)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    cube_cells, cgns_cells = (int(n) for n in done.stdout.split()[-2:])
    assert cube_cells > 0 and cgns_cells == 2
