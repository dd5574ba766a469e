"""docs/LAYOUT.md's table of which room imports which, against the imports in the code: each
room's relative imports that leave its folder name the rooms (or root modules) it uses."""

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def documented_arrows() -> dict[str, set[str]]:
    text = (REPO / "docs" / "LAYOUT.md").read_text()
    section = text[text.index("## Which room imports which") :]
    rows = re.findall(r"^\| `(\w+)` \| (.+) \|$", section, re.M)
    return {room: set(re.findall(r"`(\w+)`", imports)) for room, imports in rows}


def imported_rooms(room: str) -> set[str]:
    """The rooms and root modules `room`'s modules import beyond their own folder."""
    out = set()
    for path in (REPO / room).rglob("*.py"):
        depth = len(path.relative_to(REPO).parts) - 1  # a module of room/sub/ is 2 deep
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > depth:
                out.add(node.module.split(".")[0] if node.module else node.names[0].name)
    return out


def test_the_layout_table_names_every_arrow_of_the_rooms():
    documented = documented_arrows()
    assert set(documented) == {"volume_data", "legend", "volume_object", "export", "engine", "ops", "ui"}, documented
    for room, imports in documented.items():
        assert imported_rooms(room) == imports, room


def test_the_rooms_import_down_the_table_only():
    """Each room imports only rooms listed above it: no cycle, and the table reads top down."""
    order = list(documented_arrows())
    for i, room in enumerate(order):
        assert imported_rooms(room) & set(order) <= set(order[:i]), room
