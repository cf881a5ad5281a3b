"""``pathfollow tune`` claims its folder and study as ``sweep`` does (issue 26): another tuning into the folder is exit 2
naming it, a tuning running there (or on the same SQLite storage) refuses a second one at once, the same tuning resumes."""

import subprocess
import sys

import optuna

from pathfollow.cli import main

# stanley on the short corner course, about 0.1 s a trial (as tests/experiments/test_tuning_resume.py)
ARGS = ["tune", "--controller", "stanley", "--train", "corner", "--test", "straight", "--batch-size", "2", "--workers", "1"]


def _seeds_stored(url):
    study = optuna.load_study(study_name="pathfollow-tune-stanley", storage=url)
    return study.user_attrs["pathfollow"]["seed"], len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,)))


def test_another_tuning_into_the_folder_is_refused_and_the_same_one_resumes(tmp_path, capsys):
    out = tmp_path / "t"
    assert main([*ARGS, "--budget", "4", "--out", str(out)]) == 0
    gains = (out / "gains.toml").read_bytes()
    capsys.readouterr()
    assert main([*ARGS, "--budget", "4", "--seed", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"invalid --out='{out}'" in err and "belongs to a tune of 4 trials" in err, err
    assert (out / "gains.toml").read_bytes() == gains and _seeds_stored(f"sqlite:///{out / 'study.db'}") == (0, 4)
    # the same tuning with a larger budget is the same study: it resumes and extends it
    assert main([*ARGS, "--budget", "6", "--out", str(out)]) == 0
    assert "resumed: 4 trial(s)" in capsys.readouterr().err
    assert _seeds_stored(f"sqlite:///{out / 'study.db'}") == (0, 6)


def test_a_second_tuning_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "t"
    command = [sys.executable, "-m", "pathfollow.cli", *ARGS, "--budget", "30"]
    first = subprocess.Popen([*command, "--out", str(out)], stderr=subprocess.PIPE, text=True)
    try:
        for line in first.stderr:  # trial 1 is committed: the first tuning holds the folder and its study.db
            if "trial 1/30 " in line:
                break
        same = subprocess.run([*command, "--out", str(out)], capture_output=True, text=True, timeout=120)
        url = f"sqlite:///{out / 'study.db'}"
        shared = subprocess.run([*command, "--out", str(tmp_path / "other"), "--storage", url], capture_output=True, text=True, timeout=120)
        rest = first.communicate(timeout=300)[1]
    finally:
        first.kill()
        first.wait()
    assert first.returncode == 0, rest
    assert same.returncode == 2 and f"invalid --out='{out}'" in same.stderr, same.stderr
    assert f"another pathfollow process (pid {first.pid}) is writing this folder now" in same.stderr
    assert shared.returncode == 2 and f"invalid --storage='{url}'" in shared.stderr and "another pathfollow process" in shared.stderr, shared.stderr
    assert not (tmp_path / "other").exists()  # refused before it claimed a folder of its own
    assert _seeds_stored(url) == (0, 30)  # one tuning's 30 trials, none twice
    again = subprocess.run([*command, "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and "resumed: 30 trial(s)" in again.stderr, again.stderr


def test_a_bad_storage_url_is_refused_before_the_folder_is_claimed(tmp_path, capsys):
    assert main([*ARGS, "--budget", "2", "--storage", "nonsense", "--out", str(tmp_path / "o")]) == 2
    assert "invalid --storage='nonsense'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
