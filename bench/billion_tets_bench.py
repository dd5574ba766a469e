"""A billion tetrahedra at 1920x1080 on one machine (issue 28): as tiles, each process holding
only its tile's cells.

The mesh is the Delta Wing stand-in (fixtures.grids) of `--side`³ points, 5 (side - 1)³
tetrahedra: side 586 gives 1,000,188,625. Whole it does not fit: the core's structures take
about 26 bytes a tetrahedron (26 GB), this machine has 24 GB. So:

1. `write`: the grid is written to an XML `.vtu` (appended data in zlib blocks, 64-bit
   headers, as VTK's writers make them) one layer of cells at a time, never held whole:
   points float32, connectivity int32, offsets the smallest unsigned type that holds them,
   a point field `vorticity` float32. Its range is
   kept beside it (a `.json`): a tile's process sees only its own cells, and every tile must
   map the field through one transfer function.
2. `render`: the frame is cut into `--tiles` bands of rows. Each band is a process of its own
   that reads the file with the band's camera as its view (the reader drops the cells no ray
   of the band can reach, cellcast_core.read_vtk(views=...)), builds the mesh of what is
   left and renders the band with EME; it reports its peak memory (VmHWM), the cells it kept
   and its times. The bands are laid side by side into the frame (written as a PNG).

`--check` also renders the frame from the whole file, read and built without culling, and
compares the tiled frame with it bit for bit (on a small grid: tests/test_billion_tets_bench.py).

    .venv/bin/python -m bench.billion_tets_bench [--side 586] [--tiles 8] [--file /tmp/x.vtu]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np

from bench.measure import peak_rss_mb
from bench.scene import semi_transparent_tf
from fixtures.cameras import look_at
from fixtures.grids import delta_wing_geometry
from volume_data.structured import hex_parity, split_hexes_into_five_tets, structured_hexes

SIZE = (1920, 1080)
VTK_TETRA = 10
FIELD = "vorticity"


# zlib blocks of this many bytes (VTK's compressed layout: a header of block counts and sizes,
# then the blocks; VTK's writers use 32 KiB): the grid's regular connectivity shrinks
# several-fold, so a billion tetrahedra fit this machine's disk, and the culling reader,
# which reads 2^18 cells (4 MiB of connectivity) at a time and inflates a chunk's two end
# blocks twice, inflates a sixteenth more than the file holds (8 MiB blocks made it two to
# three times as much).
BLOCK = 1 << 18
OFFSET_DIGITS = 20  # the XML's offsets are written once the blocks' sizes are known


def _arrays(side: int, offsets_type: str) -> list[tuple[str, str, int, object]]:
    """(name, VTK type, components, chunks) of every array in file order; `chunks` makes the
    array's bytes a layer at a time."""
    dims = (side, side, side)
    per_layer = 5 * (side - 1) ** 2

    def layers_of_points(which):
        for k in range(side):
            values = delta_wing_geometry(dims, [k])[which]
            yield values.astype("<f4").tobytes()

    def connectivity():
        for k in range(side - 1):
            layer = slice(k, k + 1)
            hexes = structured_hexes(dims, layers=layer)
            yield split_hexes_into_five_tets(hexes, hex_parity(dims, layer)).astype("<i4").tobytes()

    def offsets():
        dtype = "<u4" if offsets_type == "UInt32" else "<u8"
        for k in range(side - 1):  # VTK's offsets are the cells' ends
            yield (4 * (k * per_layer + np.arange(1, per_layer + 1, dtype=np.uint64))).astype(dtype).tobytes()

    def types():
        for _ in range(side - 1):
            yield np.full(per_layer, VTK_TETRA, dtype=np.uint8).tobytes()

    return [
        (FIELD, "Float32", 1, layers_of_points(1)),
        ("points", "Float32", 3, layers_of_points(0)),
        ("connectivity", "Int32", 1, connectivity()),
        ("offsets", offsets_type, 1, offsets()),
        ("types", "UInt8", 1, types()),
    ]


def _xml(n_points: int, n_cells: int, arrays, at: dict) -> str:
    """The XML before the appended data, `at[name]` each array's offset in it."""

    def array(name, vtk_type, components):
        label = "" if name == "points" else f' Name="{name}"'
        return (
            f'<DataArray type="{vtk_type}"{label} NumberOfComponents="{components}" format="appended" '
            f'offset="{at.get(name, 0):0{OFFSET_DIGITS}d}"/>'
        )

    tags = {name: array(name, vtk_type, components) for name, vtk_type, components, _ in arrays}
    return f"""<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64" compressor="vtkZLibDataCompressor">
<UnstructuredGrid><Piece NumberOfPoints="{n_points}" NumberOfCells="{n_cells}">
<PointData Scalars="{FIELD}">{tags[FIELD]}</PointData>
<Points>{tags["points"]}</Points>
<Cells>{tags["connectivity"]}{tags["offsets"]}{tags["types"]}</Cells>
</Piece></UnstructuredGrid>
<AppendedData encoding="raw">
_"""


def _write_compressed(out, chunks, size: int) -> None:
    """One array as VTK's zlib blocks: [count, block size, last block's size, each block's
    compressed size] (UInt64; the last's size 0 when it is full), then the blocks. The sizes are filled in once the blocks are
    written (the header's room is known from `size`)."""
    count = -(-size // BLOCK)
    header_at = out.tell()
    out.write(bytes(8 * (3 + count)))
    sizes, pending = [], b""
    for chunk in chunks:
        pending += chunk
        while len(pending) >= BLOCK:
            block, pending = pending[:BLOCK], pending[BLOCK:]
            sizes.append(out.write(zlib.compress(block, 1)))
    if pending:
        sizes.append(out.write(zlib.compress(pending, 1)))
    assert len(sizes) == count, (len(sizes), count)
    end = out.tell()
    out.seek(header_at)
    out.write(np.array([count, BLOCK, size % BLOCK, *sizes], dtype="<u8").tobytes())  # 0: the last block full
    out.seek(end)


def write_grid(path: Path, side: int) -> dict:
    """Writes the stand-in of side³ points to `path` a layer at a time, zlib-compressed; returns
    what it wrote (and keeps it in `path`.json): cells, points, the field's range, seconds, bytes."""
    start = time.perf_counter()
    n_points, n_cells = side**3, 5 * (side - 1) ** 3
    if n_points >= 2**31:
        raise SystemExit(f"side {side}: {n_points} points do not fit int32 connectivity")
    offsets_type = "UInt32" if 4 * n_cells < 2**32 else "UInt64"
    arrays = _arrays(side, offsets_type)
    item = {"Float32": 4, "Int32": 4, "UInt32": 4, "UInt64": 8, "UInt8": 1}
    low, high = np.inf, -np.inf

    def field_range(chunks):  # the range of the values as stored
        nonlocal low, high
        for chunk in chunks:
            values = np.frombuffer(chunk, dtype="<f4")
            low, high = min(low, float(values.min())), max(high, float(values.max()))
            yield chunk

    at = {}
    with open(path, "wb") as out:
        out.write(_xml(n_points, n_cells, arrays, at).encode())
        data_start = out.tell()
        for name, vtk_type, components, chunks in arrays:
            at[name] = out.tell() - data_start
            count = n_points if name in (FIELD, "points") else n_cells * (4 if name == "connectivity" else 1)
            chunks = field_range(chunks) if name == FIELD else chunks
            _write_compressed(out, chunks, count * components * item[vtk_type])
        out.write(b"\n</AppendedData>\n</VTKFile>\n")
        out.seek(0)
        out.write(_xml(n_points, n_cells, arrays, at).encode())  # the same length: fixed-width offsets
    written = dict(
        side=side,
        cells=n_cells,
        points=n_points,
        range=[low, high],
        write_s=time.perf_counter() - start,
        bytes=path.stat().st_size,
    )
    Path(f"{path}.json").write_text(json.dumps(written))
    return written


def camera_args(size) -> dict:
    """An oblique perspective view of the whole wing (its points lie in [0, 2.3] x [-1, 1] x [0, 1]),
    16:9, `size` = (width, height) pixels."""
    cam_to_world = look_at((4.2, -3.6, 2.6), (1.15, 0.0, 0.4))
    return dict(
        cam_to_world=cam_to_world,
        projection="perspective",
        width=size[0],
        height=size[1],
        frame=(-0.4, 0.4, -0.225, 0.225),
    )


def band(tile: int, tiles: int, size) -> tuple[int, int, int, int]:
    """The region (x0, y0, x1, y1) of band `tile` of `tiles`: whole rows, as even as they go."""
    rows = [size[1] * t // tiles for t in range(tiles + 1)]
    return (0, rows[tile], size[0], rows[tile + 1])


def transfer_function(written: dict):
    """The benchmark's ramp over the field's range of the whole file (not of a tile's cells)."""
    import cellcast_core

    corners = np.array([[0.0, -1.0, 0.0], [2.3, 1.0, 1.0]])
    return cellcast_core.TransferFunction(**semi_transparent_tf(corners, np.array(written["range"])))


def render_region(path: Path, size, region, threads: int, culled: bool = True) -> dict:
    """Reads `path` culled to `region`'s view (or whole), builds and renders it: the region's
    image and what it cost."""
    import cellcast_core

    written = json.loads(Path(f"{path}.json").read_text())
    camera = cellcast_core.Camera(**camera_args(size), region=region)
    start = time.perf_counter()
    views = [camera] if culled else None
    data = cellcast_core.read_vtk(str(path), views=views)
    read_s = time.perf_counter() - start
    if culled and len(data["connectivity"]) == 0:  # a band that sees none of the mesh: nothing to build
        x0, y0, x1, y1 = region
        empty = dict(kept_cells=0, structures_bytes=0, build_s=0.0, render_s=0.0, failed=0)
        return dict(
            image=np.zeros((y1 - y0, x1 - x0, 4), np.float32),
            region=list(region),
            read_s=read_s,
            **empty,
            peak_rss_mb=peak_rss_mb(),
        )
    cells = data["connectivity"].reshape(-1, 4)  # uint32: adopted in place
    points = np.asarray(data.pop("points"), dtype=np.float64)  # Float32 as read: widened once, adopted
    # whole: the file's cell count and bounds, so that the tolerances and the typical cell size
    # are the whole mesh's and the band renders as the whole file would (docs/CORE_API.md).
    mesh = cellcast_core.Mesh(points, cells, point_scalars=data["point_data"][FIELD], views=views, whole=data["whole"])
    del data, cells, points  # the mesh holds what it needs
    result = cellcast_core.render(mesh, camera, transfer_function(written), method="eme", threads=threads)
    info = mesh.info()
    return dict(
        image=result.rgba,  # the region's rows
        region=list(region),
        kept_cells=info["cells"],
        structures_bytes=sum(info["bytes"].values()),
        read_s=read_s,
        build_s=info["build_s"],
        render_s=result.stats["render_s"],
        failed=int(result.stats["failed_pixels"]),
        peak_rss_mb=peak_rss_mb(),
    )


def run_tile(path: Path, size, tile: int, tiles: int, threads: int, out: Path) -> dict:
    """Tile `tile` in a process of its own (its peak memory is its alone); its image goes to `out`."""
    done = subprocess.run(
        [sys.executable, "-m", "bench.billion_tets_bench", "--file", str(path), "--tile", f"{tile}/{tiles}"]
        + ["--size", str(size[0]), str(size[1]), "--threads", str(threads), "--out", str(out)],
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent.parent)),
    )
    if done.returncode != 0:
        raise SystemExit(f"tile {tile}/{tiles} failed:\n{done.stdout[-3000:]}{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def assemble(tiles: list[dict], images: Path, size) -> np.ndarray:
    frame = np.zeros((size[1], size[0], 4), dtype=np.float32)
    for t, tile in enumerate(tiles):
        x0, y0, x1, y1 = tile["region"]
        frame[y0:y1, x0:x1] = np.load(images / f"tile{t}.npy")
    return frame


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--side", type=int, default=586)
    parser.add_argument("--tiles", type=int, default=8)
    parser.add_argument("--size", type=int, nargs=2, default=SIZE, metavar=("WIDTH", "HEIGHT"))
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--file", type=Path, default=Path("/tmp/cellcast-billion-tets.vtu"))
    parser.add_argument("--keep-file", action="store_true", help="leave the .vtu (tens of GB) where it is")
    parser.add_argument("--png", type=Path, help="write the assembled frame here")
    parser.add_argument("--check", action="store_true", help="also render the frame whole and compare")
    parser.add_argument("--tile", help=argparse.SUPPRESS)  # K/N: a tile's own process
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.tile:
        tile, tiles = (int(n) for n in args.tile.split("/"))
        report = render_region(args.file, args.size, band(tile, tiles, args.size), args.threads)
        np.save(args.out / f"tile{tile}.npy", report.pop("image"))
        print(json.dumps(report))
        return
    if not (args.file.exists() and json.loads(Path(f"{args.file}.json").read_text())["side"] == args.side):
        written = write_grid(args.file, args.side)
    else:
        written = json.loads(Path(f"{args.file}.json").read_text())
    images = args.file.parent / f"{args.file.stem}-tiles"
    images.mkdir(exist_ok=True)
    tiles = [run_tile(args.file, args.size, t, args.tiles, args.threads, images) for t in range(args.tiles)]
    frame = assemble(tiles, images, args.size)
    report = dict(written=written, tiles=tiles, peak_rss_mb=max(t["peak_rss_mb"] for t in tiles))
    if args.check:
        whole = render_region(args.file, args.size, (0, 0, *args.size), args.threads, culled=False)
        report["identical"] = bool(np.array_equal(whole.pop("image"), frame))
        report["whole"] = whole
    if args.png:
        import matplotlib.pyplot as plt

        over_dark = frame[..., :3] + (1.0 - frame[..., 3:]) * 0.1  # premultiplied, over a dark grey
        plt.imsave(args.png, np.clip(over_dark, 0.0, 1.0))
    if not args.keep_file:
        args.file.unlink()
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
