"""The early-stopping monitor of ``refine`` (:class:`pwaopt.pwarx.early_stopping.Monitor`)."""

import numpy as np
import pytest

from pwaopt.pwarx.early_stopping import Monitor


def _calls(held_out, patience, train=None, val_start=1.0, train_limit=np.inf):
    """The monitor's answers (0 go on, 1 stop) to iterates scoring ``held_out`` in turn, and the monitor."""
    train = [0.0] * len(held_out) if train is None else train
    scores = iter(zip(train, held_out))
    mon = Monitor(1, 0, lambda x: next(scores), train_limit, val_start, patience)
    answers = []
    for k in range(len(held_out)):
        answers.append(int(mon.eval([np.full(1, float(k))])[0]))
        if answers[-1]:
            break
    return answers, mon


@pytest.mark.parametrize("patience", [1, 2, 3])
def test_patience_counts_steps_after_the_start(patience):
    # the start (iteration 0) scores its own held-out cost: no improvement, yet no step either
    answers, mon = _calls([1.0] + [1.0] * 10, patience)
    assert answers == [0] * patience + [1]
    assert mon.stopped and mon.best_x is None and mon.best_iter == -1


def test_an_improvement_resets_the_count_and_is_kept():
    answers, mon = _calls([1.0, 0.9, 0.95, 0.8, 0.85, 0.86], patience=2)
    assert answers == [0, 0, 0, 0, 0, 1]
    assert mon.best_iter == 3 and mon.best_val == 0.8 and mon.best_x[0] == 3.0


def test_iterates_above_the_training_limit_are_not_kept():
    answers, mon = _calls([0.5, 0.4], patience=None, train=[2.0, 0.5], train_limit=1.0)
    assert answers == [0, 0] and not mon.stopped
    assert mon.best_iter == 1 and mon.best_val == 0.4


def test_reset_starts_a_new_run():
    _, mon = _calls([1.0, 1.0], patience=1)
    assert mon.stopped
    mon.reset(1.0)
    assert (mon.history, mon.best_x, mon.best_iter, mon.since_best, mon.stopped) == ([], None, -1, 0, False)
