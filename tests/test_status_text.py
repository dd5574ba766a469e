"""The viewport's status text of an error: one line, file names rather than paths."""

from messages import STATUS_CHARACTERS, short_message


def test_paths_become_file_names_and_the_line_is_cut():
    message = (
        "Cellcast: Object 'fire': no point field 'zz' in /work/shared/data/real/fire_ug.vtu; available: "
        + ", ".join(f"field_{i} (point)" for i in range(30))
    )
    short = short_message(message)
    assert short.startswith("Cellcast: Object 'fire': no point field 'zz' in fire_ug.vtu; available: field_0 (point)")
    assert len(short) == STATUS_CHARACTERS and short.endswith("…")
    assert short_message(r"volume file C:\data\case\wing.cgns not found") == "volume file wing.cgns not found"
    assert short_message("Object 'a' has no field chosen") == "Object 'a' has no field chosen"
