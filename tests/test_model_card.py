"""The model card's comparison with the previous model (benchmarks/write_model_card.py): data-free."""
from __future__ import annotations

from benchmarks.write_model_card import comparison_lines, comparison_rows


def results(capture: float, group: float, ratio: float, speed: float, fid: float) -> dict:
    groups = {"per-joint speed (mean)": {"accuracy": group, "generated_over_real": ratio}}
    return {"capture_test": {"overall": {"accuracy": capture}, "groups": groups,
                             "labels": {"walk": {"accuracy": capture}, "run": {"accuracy": 1.0}, "few": {"accuracy": None}}},
            "paraphrase_controls": {"controls": {"speed": {"fraction": speed}}},
            "model_quality": {"controls": {"walks_backward_moves_back": 0.85, "turn_left_degrees": 92.0,
                                           "speeds_m_s": {"walks": 1.0}},
                              "fidelity": {"walk_speed_m_s": {"ratio": 0.9},
                                           "walk_facing_drift_deg": {"generated": 4.6, "ratio": 3.0}}},
            "evaluate": {"fid_test": fid, "acc_top1": 0.83}}


def test_every_figure_both_hold_is_shown_old_then_new():
    rows = {name: (a, b) for name, a, b in comparison_rows(results(0.91, 0.81, 0.87, 0.6, 32.6),
                                                           results(0.96, 0.86, 0.91, 0.68, 33.6))}
    assert rows["capture test, as generated: told apart"] == ("96 %", "91 %")
    assert rows["capture test: worst label"] == ("100 %", "100 %")  # a label too small to judge is left out
    assert rows["per-joint speed (mean): told apart / generated ÷ real"] == ("86 % / 0.91 ×", "81 % / 0.87 ×")
    assert rows["held-out phrasings: speed"] == ("0.68", "0.60")
    assert rows["control: turn left degrees"] == ("+92°", "+92°")
    assert rows["walk speed m s: generated ÷ real"] == ("0.90", "0.90")
    assert rows["walk facing drift deg: generated"] == ("4.6°", "4.6°")  # a bar on the value, not a ratio
    assert rows["FID (test)"] == ("33.6", "32.6") and rows["Acc top-1"] == ("0.83", "0.83")
    assert not any(name.startswith("capture test, raw") or "speeds" in name for name in rows)  # absent on both sides


def test_a_figure_the_previous_model_lacks_is_left_out():
    now = results(0.91, 0.81, 0.87, 0.6, 32.6)
    before = {k: v for k, v in results(0.96, 0.86, 0.91, 0.68, 33.6).items() if k != "evaluate"}
    names = [name for name, _, _ in comparison_rows(now, before)]
    assert "FID (test)" not in names and "held-out phrasings: speed" in names
    assert comparison_lines(now, {}, "old") == []
    assert comparison_lines(now, before, "ems-small of abc123")[1] == "## Beside the previous model (ems-small of abc123)"
