"""Frame sequences (volume_data/frame_sequences.py): the import, the render and the
sequence's range agree on which file is which frame."""

from volume_data.frame_sequences import frame_file, frame_files, frame_sequence, is_sequence


def touch(folder, *names):
    for name in names:
        (folder / name).write_text("")


def test_frame_file_zero_pads_to_the_placeholder_and_grows_past_it(tmp_path):
    pattern = str(tmp_path / "flow_####.vtu")
    assert frame_file(pattern, 7) == str(tmp_path / "flow_0007.vtu")
    assert frame_file(pattern, 12345) == str(tmp_path / "flow_12345.vtu")
    assert frame_file(str(tmp_path / "single.vtu"), 3) == str(tmp_path / "single.vtu")
    assert is_sequence(pattern) and not is_sequence(str(tmp_path / "single.vtu"))


def test_frame_files_are_exactly_the_files_frame_file_names(tmp_path):
    touch(tmp_path, "flow_0002.vtu", "flow_0001.vtu", "flow_12345.vtu", "flow_00003.vtu", "flow_01.vtu",
          "flow_0004.vtk", "other_0005.vtu")
    found = frame_files(str(tmp_path / "flow_####.vtu"))
    assert found == [(1, str(tmp_path / "flow_0001.vtu")), (2, str(tmp_path / "flow_0002.vtu")),
                     (12345, str(tmp_path / "flow_12345.vtu"))]


def test_a_numbered_file_with_a_sibling_is_a_sequence_from_its_first_number(tmp_path):
    touch(tmp_path, "run_0003.vtu", "run_0004.vtu", "lone_0001.vtu", "plain.vtu")
    assert frame_sequence(str(tmp_path / "run_0004.vtu")) == (str(tmp_path / "run_####.vtu"), 3)
    assert frame_sequence(str(tmp_path / "lone_0001.vtu")) is None
    assert frame_sequence(str(tmp_path / "plain.vtu")) is None
