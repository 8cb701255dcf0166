"""The verdicts in words follow the numbers: the same tables with the numbers turned round give
the opposite sentence (hand-made tables in the report's CSV shape)."""

from __future__ import annotations

from functools import partial

import pandas as pd
import pytest
import helpers
from helpers import robustness_row

from pco.studies import verdicts


def table_i(deeppco_04: float) -> pd.DataFrame:
    rows = {"Two-stream": 0.21, "ResNet18": 0.20, "DeepVO": 0.26, "PointNet": 0.24,
            "PointGrid": 0.24, "DeepPCO": deeppco_04, "Mean motion (training mean)": 0.174}
    return pd.DataFrame({"04: t_rel (m)": rows}).rename_axis("model")


def test_deeppco_against_the_floor_in_words():
    worse = verdicts.versus_floor(table_i(0.365), "04")
    assert "is 110 % above the mean-motion predictor's (0.174 m), so it is worse" in worse
    assert "it is the worst of the 6 networks, and 0 of the 6 get below that floor" in worse
    better = verdicts.versus_floor(table_i(0.087), "04")
    assert "50 % below" in better and "so it is better" in better and "the best of the 6" in better


def test_the_floor_is_judged_on_deeppcos_mean_over_seeds_where_the_table_has_it():
    table = pd.concat([table_i(0.205), pd.DataFrame({"04: t_rel (m)": {
        "DeepPCO, mean of 3 seeds": 0.16}})])
    line = verdicts.versus_floor(table, "04")
    assert line == ("On 04 DeepPCO, mean of 3 seeds has t_rel 0.160 m, 8 % below the mean-motion "
                    "predictor's (0.174 m), so it is better than knowing only the average motion; "
                    "its first seed (0.205 m) is the 2nd of the 6 networks' single runs, and 0 of "
                    "the 6 get below that floor.")
    table.loc["DeepPCO, mean of 3 seeds", "04: t_rel (m)"] = 0.19  # the mean decides, not the seed
    assert "9 % above" in verdicts.versus_floor(table, "04")
    assert "so it is worse" in verdicts.versus_floor(table, "04")
    # a tie is not a lead: ResNet18 at DeepPCO's 0.20, PointGrid on the floor itself
    table.loc["DeepPCO", "04: t_rel (m)"] = 0.20
    table.loc["PointGrid", "04: t_rel (m)"] = 0.174
    line = verdicts.versus_floor(table, "04")
    assert "its first seed (0.200 m) is the 2nd of the 6" in line  # PointGrid only
    assert "0 of the 6 get below that floor" in line
    with pytest.raises(verdicts.VerdictError) as error:
        verdicts.versus_floor(table.drop(index="DeepPCO"), "04")
    assert str(error.value) == ("Table I has no DeepPCO row; rows ['Two-stream', 'ResNet18', "
                                "'DeepVO', 'PointNet', 'PointGrid', 'Mean motion (training mean)', "
                                "'DeepPCO, mean of 3 seeds']")


def test_the_held_out_verdict_judges_deeppcos_mean_and_ranks_its_first_seed_among_single_runs():
    table = pd.DataFrame({"val: t_rel (m)": [0.20, 0.11, 0.12, 0.18, 0.15],
                          "held out: t_rel (m)": [0.25, 0.16, 0.10, 0.20, 0.125]},
                         index=["Mean motion (training mean)", "DeepPCO",
                                "DeepPCO, mean of 3 seeds", "Two-stream", "ResNet18"])
    line = verdicts.held_out(table, ["08", "09", "11"], ["08", "09"])
    # the mean (0.100) would be the best; the first seed (0.160) is ranked, behind ResNet18's run
    assert line == ("On 3 drives held out from every training (08, 09, 11), whole, DeepPCO, mean "
                    "of 3 seeds has t_rel 0.100 m, 60 % below the mean-motion predictor's 0.250 m; "
                    "its first seed (0.160 m) is the 2nd of the 3 networks' single runs; on the "
                    "pooled pairs of 08 and 09 alone, which pick each run's epoch, 0.120 m, 40 % "
                    "below its 0.200 m.")
    table.loc["DeepPCO", "held out: t_rel (m)"] = 0.11
    assert "(0.110 m) is the best of the 3 networks' single runs" in verdicts.held_out(
        table, ["08", "09", "11"], ["08", "09"])
    table.loc["DeepPCO", "held out: t_rel (m)"] = 0.21
    assert "(0.210 m) is the worst of the 3 networks' single runs" in verdicts.held_out(
        table, ["08", "09", "11"], ["08", "09"])


def test_eq5_takes_the_weaker_translation_only_where_it_is():
    def table(t_trans):
        return pd.DataFrame({"04: t_rel (m)": {"Translation sub-network only": t_trans,
                                               "FlowNet orientation sub-network only": 0.25},
                             "04: r_rel (deg)": {"Translation sub-network only": 0.19,
                                                 "FlowNet orientation sub-network only": 0.18}})
    assert "takes the weaker translation (from the Translation Sub-Network) on 1 of 1" in \
        verdicts.eq5(table(0.40), ["04"])
    assert "takes the better translation" in verdicts.eq5(table(0.20), ["04"])
    assert "takes the better orientation (from FlowNet)" in verdicts.eq5(table(0.20), ["04"])


def prior_rows(plain: dict, guided: dict, featureless=(2, 0.07, 10, 4.3)):
    rows = helpers.prior_rows(plain, "kiss-icp") + helpers.prior_rows(guided, "kiss-icp + deeppco")
    a, ta, b, tb = featureless
    rows += [{"drive": "featureless", "skip": 1, "method": "kiss-icp", "failures": a,
              "t_err_pct": ta},
             {"drive": "featureless", "skip": 1, "method": "kiss-icp + deeppco", "failures": b,
              "t_err_pct": tb}]
    return rows


def test_the_learned_guess_fails_earlier_or_later_in_words():
    earlier = verdicts.prior(prior_rows({1: 1, 5: 0, 6: 6}, {1: 1, 5: 16, 6: 23}), "10")
    assert earlier[0].endswith("the learned guess makes it fail earlier.")
    assert ("constant-velocity guess fails more often than with every scan from every 6th scan "
            "on, and from DeepPCO's guess from every 5th scan on") in earlier[0]
    assert earlier[1].endswith("fails on 10 frames against 2 from constant velocity and drifts "
                               "4.30 % against 0.07 % (61x worse).")
    later = verdicts.prior(prior_rows({1: 0, 5: 3}, {1: 0, 5: 0}, (5, 2.0, 1, 1.0)), "10")
    assert later[0].endswith("fail later.") and later[1].endswith("(2.0x better).")


def test_a_corruption_that_improves_icp_is_said_so_per_drive():
    row = partial(robustness_row, "noise")

    rows = [row(0.0, "kiss-icp", "04", 0.18), row(0.1, "kiss-icp", "04", 0.03),
            row(0.0, "kiss-icp", "10", 0.04), row(0.1, "kiss-icp", "10", 0.09),
            row(0.0, "deeppco", "04", 0.36), row(0.1, "deeppco", "04", 0.36),
            row(0.0, "deeppco", "10", 0.16), row(0.1, "deeppco", "10", 0.17)]
    lines = verdicts.robustness(rows)
    assert lines[0] == ("noise, t_rel twice its clean value: on 04 none: KISS-ICP improves "
                        "(x0.17 at 0.1 m), DeepPCO never (x1.00 at most); on 10 KISS-ICP "
                        "first: KISS-ICP at 0.1 m (x2.25), DeepPCO never (x1.06 at most).")
    assert "(noise on 04)" in lines[1] and "points at the simulated world, not at ICP" in lines[1]
    short = verdicts.robustness_short(rows)
    assert short.startswith("noise: none on 04, KISS-ICP at 0.1 m on 10.")


def test_the_limits_line_gives_deeppcos_own_epochs_where_its_recipe_sets_them():
    from pco.config.profile import load_config

    cfg = load_config("quick").to_dict()
    assert "and 3 epochs of DeepPCO against the paper's" in verdicts.limits(cfg)
    cfg["recipes"].pop("deeppco")
    assert "and 4 epochs of DeepPCO against" in verdicts.limits(cfg)
    assert "synthetic drives of 200 scans" in verdicts.limits(cfg)


def _bias_rows(rows):
    return pd.DataFrame([{"sequence": s, "drive": kind, "first half (%)": a, "second half (%)": b}
                         for s, kind, a, b in rows])


def test_the_unseen_styles_verdict_sets_them_beside_the_training_styles_with_the_bias():
    table = pd.DataFrame({"held out: t_rel (m)": [0.20, 0.11, 0.10],
                          "unseen styles: t_rel (m)": [0.30, 0.25, 0.24]},
                         index=["Mean motion (training mean)", "DeepPCO",
                                "DeepPCO, mean of 3 seeds"])
    unseen = pd.DataFrame({"unseen-style drive": [30, 31]})
    bias = _bias_rows([(8, "held out, training style", 2.0, -3.0),
                       (30, "held out, unseen style", -12.0, 4.0),
                       (31, "held out, unseen style", 5.0, 9.5)])
    line = verdicts.unseen_styles(table, unseen, bias)
    assert line == ("On 2 drives of styles no training drive has (30, 31), DeepPCO, mean of 3 "
                    "seeds has t_rel 0.240 m, 20 % below the mean-motion predictor's 0.300 m, "
                    "against 50 % below on the held-out drives of the training styles; its "
                    "forward speed errs by -12 to +10 % (2 of 4 halves within +-5 %) on them, by "
                    "-3 to +2 % (2 of 2 halves within +-5 %) on the training styles'.")
    table.loc["DeepPCO, mean of 3 seeds", "unseen styles: t_rel (m)"] = 0.36
    assert "20 % above the mean-motion predictor's 0.300 m" in verdicts.unseen_styles(
        table, unseen, bias)
    with pytest.raises(verdicts.VerdictError):
        verdicts.unseen_styles(table.drop(columns="unseen styles: t_rel (m)"), unseen, bias)


def test_the_test_drive_verdict_gives_the_bias_in_percent_where_the_table_has_it():
    drives = pd.DataFrame({"sequence": ["00", "01", "04"], "split": ["train", "train", "test"],
                           "forward motion (m/frame)": [1.0, 2.0, 1.5]})
    halves = pd.DataFrame({"DeepPCO on": ["04: first half", "04: second half"],
                           "forward bias (m)": [-0.15, 0.06], "forward bias (%)": [-10.0, 4.0]})
    assert verdicts.test_drive(drives, halves, "04") == (
        "04 drives 1.50 m/frame, faster than 1 of the 2 training drives; DeepPCO's forward step "
        "is 0.15 m/frame (10 %) too short in its first half and 0.06 m/frame (4 %) too long in "
        "its second.")
    line = verdicts.test_drive(drives, halves.drop(columns="forward bias (%)"), "04")
    assert "0.15 m/frame too short" in line


def two_guess_rows(plain: dict, two: dict, featureless=(0.06, 0.065), fps=(8.0, 3.2)):
    """The skip sweep of drive 10 and the featureless road, for KISS-ICP from constant
    velocity (``plain``: skip -> failures) and from two guesses (``two``)."""
    rows = []
    for method, counts, t_err, speed in (("kiss-icp", plain, featureless[0], fps[0]),
                                         ("kiss-icp two guesses", two, featureless[1], fps[1])):
        rows += [{**r, "fps": speed} for r in helpers.prior_rows(counts, method)]
        rows.append({"drive": "featureless", "skip": 1, "method": method, "failures": 0,
                     "t_err_pct": t_err, "fps": speed})
    return rows


def test_the_two_guesses_are_judged_against_constant_velocity_in_words():
    lines = verdicts.two_guesses(two_guess_rows({1: 1, 5: 1, 6: 11}, {1: 1, 5: 0, 6: 4}), "10")
    assert lines[0] == (
        "KISS-ICP from two guesses (constant velocity's and DeepPCO's, keeping the registration "
        "that fits the local map better) fails on no more frames than from constant velocity on "
        "every drive of the study; at every 6th scan of drive 10, where constant velocity starts "
        "failing, 4 frames against 11 (fewer).")
    assert lines[1] == ("On the featureless road it drifts 0.07 % against 0.06 % from constant "
                        "velocity (8 % above it).")
    assert lines[2].startswith("It costs time: 3.2 frames per second against the plain run's "
                               "8.0, 2.5x slower")
    # a miss says where and by how much
    worse = verdicts.two_guesses(two_guess_rows({1: 0, 5: 2, 6: 11}, {1: 1, 5: 2, 6: 11}), "10")
    assert ("fails on more frames than from constant velocity on 1 of the 4 drives: 10, every "
            "1 (1 against 0); at every 5th scan of drive 10, where constant velocity starts "
            "failing, 2 frames against 2 (as many).") in worse[0]
    never = verdicts.two_guesses(two_guess_rows({1: 0, 5: 0}, {1: 0, 5: 0}), "10")
    assert "at no skip of drive 10, so there is no failure to win back." in never[0]
    # verdicts.prior says them after its own, where the study has the two-guess rows
    rows = [{**r, "fps": 8.0} for r in prior_rows({1: 1, 5: 0, 6: 6}, {1: 1, 5: 16, 6: 23})]
    assert len(verdicts.prior(rows, "10")) == 2
    two = [r for r in two_guess_rows({1: 1, 5: 0, 6: 6}, {1: 1, 5: 0, 6: 2})
           if r["method"] == "kiss-icp two guesses"]
    with_two = verdicts.prior(rows + two, "10")
    assert len(with_two) == 5 and with_two[2].startswith("KISS-ICP from two guesses")


def test_standing_gives_the_held_out_and_unseen_lines_only_where_their_rows_are():
    # notebook 05 and the report's summary take their first lines from here, from one table set
    table = pd.concat([table_i(0.205), pd.DataFrame({"04: t_rel (m)": {
        "DeepPCO, mean of 3 seeds": 0.16}})])
    validation = pd.DataFrame({"val: t_rel (m)": [0.20, 0.11, 0.12, 0.18],
                               "held out: t_rel (m)": [0.25, 0.16, 0.10, 0.20],
                               "unseen styles: t_rel (m)": [0.30, 0.25, 0.24, 0.28]},
                              index=["Mean motion (training mean)", "DeepPCO",
                                     "DeepPCO, mean of 3 seeds", "Two-stream"])
    unseen = pd.DataFrame({"unseen-style drive": ["30"]})
    bias = _bias_rows([("30", "held out, unseen style", -12.0, 4.0)])
    alone = verdicts.standing(table, ["04"])
    assert alone == [verdicts.versus_floor(table, "04")]
    # a profile that scores nothing whole beyond the tails gets the test drives' line alone
    assert verdicts.standing(table, ["04"], validation, [], ["08"]) == alone
    held = verdicts.standing(table, ["04"], validation, ["08", "11"], ["08"])
    assert held[1] == verdicts.held_out(validation, ["08", "11"], ["08"])
    assert held[1].startswith("On 2 drives held out from every training (08, 11)")
    every = verdicts.standing(table, ["04"], validation, ["08", "11"], ["08"], unseen, bias)
    assert every[:2] == held and every[2] == verdicts.unseen_styles(validation, unseen, bias)
    assert "20 % below the mean-motion predictor's 0.300 m" in every[2]
