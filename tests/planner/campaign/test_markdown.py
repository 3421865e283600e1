"""planner.campaign.markdown: planner labels, table numbers ("–" for missing or non-finite), min/mean/max
cells, the Markdown table layout and the swept-value cells."""
from __future__ import annotations

import math

import numpy as np

from planner.campaign.aggregate import Stat
from planner.campaign.markdown import grid_cells, label, number_text, stat_texts, table


def test_label_is_the_registrys_label_or_the_name_itself():
    assert label("birrt-pvm") == "BiRRT PVM" and label("birrt-torque") == "BiRRT torque permutation"
    assert label("ompl-kpiece1") == "OMPL KPIECE1"
    assert label("my-planner") == "my-planner"              # a name from an older campaign


def test_number_text_has_fixed_digits_and_a_dash_for_missing_values():
    assert number_text(0.0172) == "0.0172" and number_text(2.0 / 3.0) == "0.6667"
    assert number_text(1234.5678, 1) == "1234.6" and number_text(3, 2) == "3.00" and number_text(-0.5, 0) == "-0"
    assert number_text(np.float64(0.125), 2) == "0.12"      # round half to even, as Python formats it
    for missing in (None, math.nan, math.inf, -math.inf):
        assert number_text(missing) == "–"


def test_stat_texts_are_min_mean_max_or_three_dashes():
    assert stat_texts(Stat(0.01, 0.015, 0.02, 2)) == ["0.0100", "0.0150", "0.0200"]
    assert stat_texts(Stat(1.0, 2.0, 3.0, 3), 2) == ["1.00", "2.00", "3.00"]
    assert stat_texts(None) == ["–", "–", "–"]


def test_table_aligns_the_first_column_left_and_the_others_right():
    assert table(["Planner", "Runs", "Proper"], [["BiRRT PVM", "20", "19/20"], ["RRT PVM", "3", "0/3"]]) == [
        "| Planner | Runs | Proper |",
        "|---|---:|---:|",
        "| BiRRT PVM | 20 | 19/20 |",
        "| RRT PVM | 3 | 0/3 |",
    ]
    assert table(["Only"], []) == ["| Only |", "|---|"]


def test_grid_cells_put_each_swept_value_in_its_keys_column():
    grid = (("dt", 0.30), ("torque_scaling", "none"))
    assert grid_cells(grid, ["torque_scaling", "connect_every", "dt"]) == ["none", "–", "0.3"]
    assert grid_cells((), ["dt"]) == ["–"] and grid_cells(grid, []) == []
