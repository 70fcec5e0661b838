"""``vcnc testpiece``: one mode, the command in the header, refused options."""

from controller.cli.app import main


def test_cli_writes_one_mode_and_refuses_bad_options(tmp_path, capsys):
    assert main(["testpiece", "--mode", "cspline", "-o", str(tmp_path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["testpiece_cspline.mpf"]
    text = (tmp_path / "testpiece_cspline.mpf").read_text()
    assert f"; made by: vcnc testpiece --tolerance 0.025 --feed 4800 --mode cspline -o {tmp_path}" in text
    assert main(["testpiece", "--tolerance", "0", "-o", str(tmp_path)]) == 2
    assert "--tolerance 0 mm" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["testpiece", "-o", str(tmp_path / "file")]) == 2


def test_non_finite_values_and_an_unwritable_folder_are_refused_before_writing(tmp_path, capsys):
    for option, value in (("--feed", "inf"), ("--feed", "nan"), ("--feed", "1e12"), ("--tolerance", "inf")):
        assert main(["testpiece", option, value, "-o", str(tmp_path / "o")]) == 2
        assert "Traceback" not in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert main(["testpiece", "-o", "/proc/vcnc-testpiece"]) == 3
    assert "cannot write the programs there" in capsys.readouterr().err
