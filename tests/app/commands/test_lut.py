"""``arreg lut build|apply`` with the orientation-aware methods, and a model applied to another receiver."""
from arreg.app.cli import main
from arreg.app.studies import orientation_dependence as st
from arreg.calib.readings_csv import write_readings
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


def test_lut_commands_build_apply_and_warn_on_another_receiver(tmp_path, capsys):
    """The orientation-aware methods through ``arreg lut build|apply``; applying to another receiver's data warns."""
    lab = Lab.from_toml(lab_path("unc-lab"))
    other = Lab.from_toml(lab_path("unc-lab-receiver-b"))
    for name, source, seed in (("train", lab, 31), ("other", other, 32)):
        readings = st.still_readings(source, *st.random_poses(source, 600, seed), seed)
        write_readings(tmp_path / f"{name}.csv", readings, [f"receiver_serial: {source.receiver_serial}"])
    model = tmp_path / "m.npz"
    assert main(["lut", "build", str(tmp_path / "train.csv"), "-o", str(model), "--method", "orientation-poly"]) == 0
    assert main(["lut", "apply", str(model), str(tmp_path / "other.csv"), "-o", str(tmp_path / "out.csv")]) == 0
    err = capsys.readouterr().err
    assert "receiver_serial UNC-RX-0522" in err and "UNC-RX-0417" in err
    assert (tmp_path / "out.csv").exists()
