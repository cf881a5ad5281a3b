"""pathfollow tune --storage: trials committed as they end, a killed tuning resumed to the uninterrupted result (issue 26)."""

import os
import signal
import subprocess
import sys

import optuna
import pandas as pd
import pytest

from pathfollow.cli import main
from pathfollow.errors import ValidationError
from pathfollow.experiments.gains_file import load_gains_file
from pathfollow.experiments.tuning import pool_evaluator, tune

# a cheap tuning: stanley on the short corner course (about 0.1 s a trial); 20 trials go past
# TPE's 10 random start-up trials, so the replay is tested on the model-based ones too
ARGS = ["tune", "--controller", "stanley", "--train", "corner", "--test", "straight", "--budget", "20", "--batch-size", "2", "--workers", "1"]
KILL_AFTER = 13  # trials committed before the SIGKILL


def _stored(url: str) -> list:
    study = optuna.load_study(study_name="pathfollow-tune-stanley", storage=url)
    return study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))


def test_sigkilled_tune_resumes_to_the_uninterrupted_result(tmp_path):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert main([*ARGS, "--out", str(whole)]) == 0
    proc = subprocess.Popen([sys.executable, "-m", "pathfollow.cli", *ARGS, "--out", str(cut)], stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:  # "trial k/20" is printed after trial k is committed
            if f"trial {KILL_AFTER}/20 " in line:
                os.kill(proc.pid, signal.SIGKILL)
                break
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    url = f"sqlite:///{cut / 'study.db'}"
    committed = len(_stored(url))
    assert KILL_AFTER <= committed < 20 and not (cut / "gains.toml").exists()
    assert main([*ARGS, "--out", str(cut)]) == 0
    # the same trials (gains, scores, statuses) and the same gains file, byte for byte
    assert (cut / "trials.csv").read_bytes() == (whole / "trials.csv").read_bytes()
    assert (cut / "gains.toml").read_bytes() == (whole / "gains.toml").read_bytes()
    trials = pd.read_csv(whole / "trials.csv")
    assert len(trials) == 20 and trials["score"].nunique() > 10
    # optuna opens the stored study: every trial once, its best the gains file's
    stored = _stored(url)
    assert [t.number for t in stored] == list(range(20))
    best = min(stored, key=lambda t: (t.value, t.number))
    assert load_gains_file(cut / "gains.toml") == {"stanley": best.params}


def test_a_stop_inside_a_batch_resumes_to_the_same_trials(tmp_path):
    kw = dict(budget=16, seed=5, batch_size=4, reading="eq14", evaluate=pool_evaluator(1))
    whole = tune("stanley", ["corner"], ["straight"], **kw)
    url = f"sqlite:///{tmp_path / 'study.db'}"

    def stop(row, best):
        if row["trial"] == 12:  # the first trial of the fourth batch is committed, its three others are not
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        tune("stanley", ["corner"], ["straight"], storage=url, on_trial=stop, **kw)
    assert len(_stored(url)) == 13
    resumed = tune("stanley", ["corner"], ["straight"], storage=url, **kw)
    assert resumed.resumed_trials == 13
    assert resumed.trials == whole.trials and resumed.tuned == whole.tuned
    # a longer budget extends it as an uninterrupted longer tuning would
    longer = tune("stanley", ["corner"], ["straight"], storage=url, **{**kw, "budget": 18})
    assert longer.trials[:16] == whole.trials and len(longer.trials) == 18


def test_a_storage_of_another_tuning_is_refused_before_any_run(tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    tune("stanley", ["corner"], ["straight"], budget=2, seed=0, batch_size=2, storage=url)
    calls = []

    def evaluate(cases):
        calls.append(cases)
        return pool_evaluator(1)(cases)

    with pytest.raises(ValidationError, match="seed 0 there, 1 now"):
        tune("stanley", ["corner"], ["straight"], budget=2, seed=1, batch_size=2, storage=url, evaluate=evaluate)
    assert calls == []
    assert main([*ARGS[:-4], "--budget", "2", "--storage", "nonsense", "--out", str(tmp_path / "o")]) == 2
