"""The paper's three claims on hand-made runs whose verdicts are known (pco.results.claims)."""

import math

import numpy as np
import pytest
from scipy import stats

from pco.results import claims


def runs(values):
    """[per seed {drive: {t_rel_m, r_rel_deg}}] from {drive: [(t, r) per seed]}."""
    seeds = len(next(iter(values.values())))
    return [{d: {"t_rel_m": v[i][0], "r_rel_deg": v[i][1]} for d, v in values.items()}
            for i in range(seeds)]


def test_the_paired_test_by_hand():
    # mean -0.1, std 0.01, n 3 -> t = -17.32, p(2-sided, 2 dof) = 0.0033
    d = [-0.09, -0.10, -0.11]
    t = np.mean(d) / (np.std(d, ddof=1) / math.sqrt(3))
    assert t == pytest.approx(-17.3205, abs=1e-3)
    test = claims.paired_test(d)
    assert test["p"] == pytest.approx(0.003317, rel=1e-3) and test["difference"] == pytest.approx(-0.1)
    assert claims.paired_test([-0.10, 0.12, -0.01])["p"] > 0.5  # no consistent sign
    assert math.isnan(claims.paired_test([-0.2])["p"])  # one seed tells nothing
    assert claims.paired_test([-0.1, -0.1, -0.1])["p"] == 0.0  # no spread: the sign is all


def table2():
    return {
        # Table II's heads of 3 DeepPCO runs: translation better at t on 04, worse on 10
        "translation_subnet": runs({"04": [(0.10, 0.5), (0.11, 0.6), (0.12, 0.55)],
                                    "10": [(0.30, 0.40), (0.31, 0.42), (0.33, 0.41)]}),
        "flownet_subnet": runs({"04": [(0.20, 0.2), (0.22, 0.3), (0.21, 0.25)],
                                "10": [(0.20, 0.20), (0.21, 0.21), (0.22, 0.22)]}),
        "deeppco": runs({"04": [(0.10, 0.2), (0.11, 0.3), (0.12, 0.25)],
                         "10": [(0.30, 0.20), (0.31, 0.21), (0.33, 0.22)]}),
        # single branch: same t on 04 seed by seed +-, clearly worse r everywhere
        "deeppco_single_branch": runs({"04": [(0.12, 0.9), (0.09, 1.0), (0.13, 0.95)],
                                       "10": [(0.25, 0.90), (0.26, 0.91), (0.24, 0.93)]}),
    }


def by_row(table, claim):
    return {k: r for k, r in table.xs(claim, level="claim").iterrows()}


def others(t04=0.40, r04=0.8, t10=0.31, r10=0.8):
    return {"two_stream": {"04": {"t_rel_m": 0.50, "r_rel_deg": 0.1},
                           "10": {"t_rel_m": 0.05, "r_rel_deg": 0.9}},
            "resnet18": {"04": {"t_rel_m": t04, "r_rel_deg": r04},
                         "10": {"t_rel_m": t10, "r_rel_deg": r10}},
            "deeppco": {"04": {"t_rel_m": 0.10, "r_rel_deg": 0.2},
                        "10": {"t_rel_m": 0.30, "r_rel_deg": 0.20}}}


def test_division_of_labour_pairs_the_heads_seed_by_seed():
    rows = by_row(claims.claims_table(others(), table2(), ["04", "10"]), 2)
    assert rows["04", "t_rel (m)"]["verdict"] == "holds"  # 0.10-0.12 vs 0.20-0.22
    assert rows["04", "t_rel (m)"]["paper's side"] == "Translation Sub-Network"
    assert rows["10", "t_rel (m)"]["verdict"] == "does not hold"  # 0.30-0.33 vs 0.20-0.22
    assert rows["04", "r_rel (deg)"]["paper's side"] == "FlowNet sub-network"
    assert rows["04", "r_rel (deg)"]["verdict"] == "holds"
    assert rows["04", "t_rel (m)"]["mean"] == pytest.approx(0.11)
    assert rows["04", "t_rel (m)"]["rival mean"] == pytest.approx(0.21)
    assert rows["10", "t_rel (m)"]["runs agreeing"] == "0 of 3"
    assert rows["04", "t_rel (m)"]["test"] == "paired t" and rows["04", "t_rel (m)"]["n"] == 3
    assert rows["04", "t_rel (m)"]["correction"] == "Holm, 4 rows"


def test_two_branches_against_one_branch():
    rows = by_row(claims.claims_table(others(), table2(), ["04", "10"]), 3)
    # t on 04: differences -0.02, +0.02, -0.01: no consistent sign
    assert rows["04", "t_rel (m)"]["verdict"] == "cannot tell"
    assert rows["04", "t_rel (m)"]["runs agreeing"] == "2 of 3"
    assert rows["04", "r_rel (deg)"]["verdict"] == "holds"
    # t on 10: one branch lower on every seed, p 0.042 alone, but 0.083 after Holm's x2
    assert rows["10", "t_rel (m)"]["p"] == pytest.approx(0.041577, rel=1e-3)
    assert rows["10", "t_rel (m)"]["p (Holm)"] == pytest.approx(2 * 0.041577, rel=1e-3)
    assert rows["10", "t_rel (m)"]["verdict"] == "cannot tell"


def test_claim_3_reads_table_iiis_two_branch_rows_not_the_deeppco_runs():
    t2 = table2()  # as under paper: the sub-networks trained alone, DeepPCO's runs apart
    t2["deeppco"] = runs({"04": [(0.9, 0.9)] * 3, "10": [(0.9, 0.9)] * 3})
    rows = by_row(claims.claims_table(others(), t2, ["04", "10"]), 3)
    # Table III's two branches: t from the Translation Sub-Network, r from the FlowNet one
    assert rows["04", "t_rel (m)"]["mean"] == pytest.approx(0.11)
    assert rows["04", "r_rel (deg)"]["mean"] == pytest.approx(0.25)
    assert rows["04", "r_rel (deg)"]["paper's side"] == "Two branches (Table III)"


def test_claim_1_tells_a_lead_inside_the_rivals_spread_from_one_far_outside_it():
    t2 = table2()
    # DeepPCO 0.10-0.12 on 04 (s 0.01): ResNet18's run at 0.115 lies inside that spread
    rows = by_row(claims.claims_table(others(t04=0.115), t2, ["04", "10"]), 1)
    assert rows["04", "t_rel (m)"]["rival"] == "ResNet18"  # the best of the others on 04 t
    assert rows["04", "t_rel (m)"]["verdict"] == "cannot tell"
    assert rows["04", "t_rel (m)"]["rival spread allowed"] == "0.0x"
    # ... at 0.40 far outside: t = (0.11 - 0.40) / (0.01 sqrt(4/3)) = -25.1, p 0.0016
    rows = by_row(claims.claims_table(others(), t2, ["04", "10"]), 1)
    row = rows["04", "t_rel (m)"]
    assert row["p"] == pytest.approx(2 * stats.t.sf(0.29 / (0.01 * math.sqrt(4 / 3)), 2))
    assert row["verdict"] == "holds"
    # the rival's runs may spread sqrt((0.29 / (t_.975 0.01))^2 - 1/3) = 6.7x DeepPCO's
    allowed = math.sqrt((0.29 / (stats.t.ppf(0.975, 2) * 0.01)) ** 2 - 1 / 3)
    assert row["rival spread allowed"] == f"{allowed:.1f}x" == "6.7x"
    assert claims.against_one_run([0.1, 0.11, 0.12], 0.40)["spread allowed"] == pytest.approx(
        allowed, rel=1e-6)
    assert by_row(claims.claims_table(others(), t2, ["04", "10"]), 2)[
        "04", "t_rel (m)"]["rival spread allowed"] == "-"  # a paired test has no single run
    assert rows["10", "t_rel (m)"]["rival"] == "Two-stream"
    assert rows["10", "t_rel (m)"]["verdict"] == "does not hold"  # 0.05 against 0.30-0.33


def test_claim_1_corrects_a_rival_picked_as_the_best_after_the_fact():
    ours = np.array([0.20, 0.21, 0.22])
    # a win of 0.10 over s 0.01 with n 3: p 0.0116 alone, three others picked from: 0.035
    t2 = {**table2(), "deeppco": runs({"04": [(t, 0.2) for t in ours],
                                        "10": [(t, 0.2) for t in ours]})}
    alone = 2 * stats.t.sf(0.10 / (0.01 * math.sqrt(4 / 3)), 2)
    res = others(t04=0.11)
    res["pointnet"] = {"04": {"t_rel_m": 0.9, "r_rel_deg": 0.9},
                       "10": {"t_rel_m": 0.9, "r_rel_deg": 0.9}}
    table = claims.best_in_table_i(res, t2, ["04"])
    assert table[0]["p"] == pytest.approx(min(1.0, 3 * alone))
    res.pop("two_stream"), res.pop("pointnet")
    assert claims.best_in_table_i(res, t2, ["04"])[0]["p"] == pytest.approx(alone)
    # a DeepPCO win is tested against the best alone: beating it is beating every one
    res["resnet18"]["04"]["t_rel_m"] = 0.31
    assert claims.best_in_table_i(res, t2, ["04"])[0]["p"] == pytest.approx(alone)


def test_holm_steps_down():
    adjusted = claims.holm([0.01, 0.04, 0.03, 0.02])
    assert adjusted == pytest.approx([0.04, 0.06, 0.06, 0.06])
    assert list(claims.holm([0.5, float("nan")]))[0] == pytest.approx(1.0)  # m counts the NaN


def test_the_smallest_detectable_difference_of_a_paired_test():
    d = [-0.09, -0.10, -0.11]
    t = claims.paired_test(d)
    se = 0.01 / math.sqrt(3)
    assert t["n"] == 3 and t["test"] == "paired t"
    assert t["smallest detectable"] == pytest.approx(
        (stats.t.ppf(0.975, 2) + stats.t.ppf(0.8, 2)) * se)


def held(values):
    """[per seed {"held_out": {"drives": {drive: t}, "drives_r": {drive: r}}}]."""
    return [{"held_out": {"drives": {d: v[0] for d, v in seed.items()},
                          "drives_r": {d: v[1] for d, v in seed.items()}}} for seed in values]


def test_claims_2_and_3_pair_the_held_out_drives_over_seed_and_drive():
    hard, easy = "12", "08"
    # the same small lead on every (seed, drive), on an easy and a hard drive
    lead = lambda base, k: {easy: (0.10 + 0.001 * k + base, 0.2), hard: (0.50 + base, 0.9)}
    validation = {"translation_subnet": held([lead(0.0, k) for k in range(3)]),
                  "flownet_subnet": held([lead(0.02, k) for k in range(3)]),
                  "deeppco_single_branch": held([lead(0.02, k) for k in range(3)])}
    table = claims.claims_table(others(), table2(), ["04", "10"], validation)
    row = table.loc[(2, "held out", "t_rel (m)")]
    assert row["n"] == 6 and row["runs agreeing"] == "6 of 6"
    assert row["verdict"] == "holds"  # unpaired, the hard drive's 0.4 would hide the 0.02
    assert row["correction"] == "Holm, 6 rows"
    assert table.loc[(3, "held out", "t_rel (m)")]["verdict"] == "holds"
    assert table.loc[(2, "held out", "r_rel (deg)")]["verdict"] == "cannot tell"  # no difference
    lines = claims.sentences(table)
    assert "over (seed, drive) on the held-out drives; Holm over the 6 rows" in lines[1]
    with pytest.raises(claims.ClaimError, match="pair up"):
        claims.held_out_rows({**validation, "deeppco_single_branch":
                              validation["deeppco_single_branch"][:2]}, "held_out")


def test_sentences_count_the_rows():
    results = {m: {d: {"t_rel_m": 1.0, "r_rel_deg": 1.0} for d in ("04", "10")}
               for m in ("two_stream", "deeppco")}
    table = claims.claims_table(results, table2(), ["04", "10"])
    lines = claims.sentences(table)
    assert len(lines) == 3
    assert lines[0].startswith("Claim 1, DeepPCO is the best of Table I's six networks: holds here;")
    assert "holds on 4 of 4" in lines[0]
    assert "against each other network's single run over the seeds; Holm over the 4 rows" in lines[0]
    # claim 2: 04 t and r hold, 10 t fails, 10 r holds (0.20-0.22 vs 0.40-0.42)
    assert "partly holds here; holds on 3 of 4; does not hold on 1 (10 t_rel)" in lines[1]
    assert "cannot tell on 2 (04 t_rel, 10 t_rel)" in lines[2]


def test_runs_that_do_not_pair_up_are_refused():
    t2 = table2()
    t2["deeppco_single_branch"] = t2["deeppco_single_branch"][:2]
    with pytest.raises(claims.ClaimError, match="pair up"):
        claims.two_branches(t2, ["04"])
    with pytest.raises(claims.ClaimError, match="deeppco_single_branch"):
        claims.two_branches({m: t2[m] for m in ("translation_subnet", "flownet_subnet")}, ["04"])
    with pytest.raises(claims.ClaimError, match="both sub-networks"):
        claims.two_branches({"deeppco": t2["deeppco"]}, ["04"])


def test_the_readme_reads_the_same_sentences_back_from_the_report_table(tmp_path):
    from pco.report.publishing import claims_lines
    from pco.results.tables import write_table

    results = {m: {d: {"t_rel_m": 0.2, "r_rel_deg": 0.5} for d in ("04", "10")}
               for m in ("two_stream", "deeppco")}
    table = claims.claims_table(results, table2(), ["04", "10"])
    write_table(table, tmp_path / "claims")
    lines = claims_lines(tmp_path / "claims.csv")
    assert lines == ["The paper's three claims on these runs (`pco.results.claims`, the report's section):",
                     "", *[f"- {s}" for s in claims.sentences(table)], ""]
    assert len(lines) == 6  # a heading, a blank line, one sentence per claim, a blank line
    assert "04 t_rel" in "".join(lines)  # the drive read back as text, not the number 4
    assert claims_lines(tmp_path / "missing.csv") == []


def test_the_tests_at_their_edges_one_seed_two_seeds_no_spread():
    # one seed: every number the row reads is there, and none is made up
    for one in (claims.paired_test([-0.2]), claims.against_one_run([0.1], 0.3)):
        assert one["n"] == 1 and one["difference"] == pytest.approx(-0.2)
        assert math.isnan(one["p"]) and math.isnan(one["smallest detectable"])
    alone = claims.against_one_run([0.1], 0.3)
    assert alone["test"] == claims.AGAINST_ONE and math.isnan(alone["spread allowed"])
    assert math.isnan(claims.against_one_run([0.1, float("nan")], 0.3)["spread allowed"])
    # two seeds are enough: -0.10, -0.12 -> t = -0.11 / (0.01414 / sqrt 2) = -11, 1 dof
    two = claims.paired_test([-0.10, -0.12])
    assert two["p"] == pytest.approx(2 * stats.t.sf(11.0, 1))
    assert two["smallest detectable"] == pytest.approx(
        (stats.t.ppf(0.975, 1) + stats.t.ppf(0.8, 1)) * 0.01)
    # 0.10, 0.12 against a run at 0.40: se = 0.01414 sqrt(1 + 1/2)
    se = np.std([0.10, 0.12], ddof=1) * math.sqrt(1.5)
    assert claims.against_one_run([0.10, 0.12], 0.40)["p"] == pytest.approx(
        2 * stats.t.sf(0.29 / se, 1))
    # no spread at all: the sign decides, and no difference is no evidence
    assert claims.paired_test([0.0, 0.0, 0.0])["p"] == 1.0
    flat = claims.against_one_run([0.5, 0.5, 0.5], 0.25)  # (exact in binary: s is 0)
    assert (flat["p"], flat["smallest detectable"], flat["spread allowed"]) == (0.0, 0.0, math.inf)
    assert claims._times(flat["spread allowed"]) == "any"
    assert claims.against_one_run([0.5, 0.5, 0.5], 0.5)["p"] == 1.0
    # a spread of 1e-9 m on 0.1 m is a spread (the tolerance is relative: 1e-9 of the largest)
    tiny = claims.paired_test([0.1, 0.1 + 1e-9, 0.1])
    assert tiny["smallest detectable"] > 0 and tiny["p"] > 0


def test_holm_keeps_nan_and_caps_at_one():
    adjusted = claims.holm([0.01, float("nan")])
    assert adjusted[0] == pytest.approx(0.02) and math.isnan(adjusted[1])
    assert list(claims.holm([0.6, 0.7])) == [1.0, 1.0]  # 1.2 and 0.7 -> at most 1


def test_a_verdict_needs_p_below_alpha_and_the_paper_side_strictly_lower():
    assert claims._read(-0.1, claims.ALPHA) == "cannot tell"  # p < ALPHA, not p <= ALPHA
    assert claims._read(-0.1, 0.01) == "holds"
    assert claims._read(0.0, 0.01) == "does not hold"  # a tie is no win


def test_a_pair_of_two_seeds_with_a_tie():
    t2 = {"translation_subnet": runs({"04": [(0.10, 0.5), (0.11, 0.6)]}),
          "flownet_subnet": runs({"04": [(0.10, 0.2), (0.21, 0.3)]})}
    t, r = claims.division_of_labour(t2, ["04"])
    # differences 0.0 and -0.1: one seed agrees (a tie does not); mean -0.05, se 0.05, t = -1
    assert t["runs agreeing"] == "1 of 2" and t["n"] == 2
    assert t["p"] == pytest.approx(0.5)  # 2 * (Cauchy's tail beyond 1) = 2 * 0.25
    assert t["std"] == pytest.approx(np.std([0.10, 0.11], ddof=1))
    assert r["paper's side"] == "FlowNet sub-network" and r["rival"] == "Translation Sub-Network"


def test_claim_1_never_takes_the_mean_motion_predictor_for_a_rival():
    results = {"deeppco": {"04": {"t_rel_m": 0.1, "r_rel_deg": 0.2}},
               "mean_motion": {"04": {"t_rel_m": 0.01, "r_rel_deg": 0.01}},  # better than all
               "mystery_net": {"04": {"t_rel_m": 0.40, "r_rel_deg": 0.8}}}
    rows = claims.best_in_table_i(results, table2(), ["04"])
    assert [r["rival"] for r in rows] == ["mystery_net", "mystery_net"]  # no display name: its own
    assert [r["rival mean"] for r in rows] == [0.40, 0.8]
    with pytest.raises(claims.ClaimError, match="claim 1 needs the other networks' runs"):
        claims.best_in_table_i({m: results[m] for m in ("deeppco", "mean_motion")}, table2(),
                               ["04"])


def test_a_beaten_claim_1_is_corrected_up_to_one_at_most():
    # ResNet18 at 0.105 under DeepPCO's 0.10-0.12: p 0.71 alone, x2 others -> 1, not 1.41
    rows = by_row(claims.claims_table(others(t04=0.105), table2(), ["04", "10"]), 1)
    row = rows["04", "t_rel (m)"]
    assert row["rival"] == "ResNet18" and row["p"] == 1.0 and row["verdict"] == "cannot tell"


def test_the_held_out_rows_name_their_sides_and_need_every_model():
    one_seed = {m: held([{"08": (t, 0.2), "12": (t + 0.4, 0.9)}]) for m, t in
                (("translation_subnet", 0.1), ("flownet_subnet", 0.2),
                 ("deeppco_single_branch", 0.3))}
    rows = claims.held_out_rows(one_seed, "held_out")
    assert [(r["claim"], r["metric"], r["paper's side"], r["rival"], r["n"]) for r in rows] == [
        (2, "t_rel (m)", "Translation Sub-Network", "FlowNet sub-network", 2),
        (2, "r_rel (deg)", "FlowNet sub-network", "Translation Sub-Network", 2),
        (3, "t_rel (m)", "Two branches (Table III)", "Single branch FC", 2),
        (3, "r_rel (deg)", "Two branches (Table III)", "Single branch FC", 2)]
    assert (rows[0]["mean"], rows[0]["rival mean"]) == pytest.approx((0.3, 0.4))  # 08 and 12
    with pytest.raises(claims.ClaimError, match="no held-out scores of flownet_subnet"):
        claims.held_out_rows({m: v for m, v in one_seed.items() if m != "flownet_subnet"},
                             "held_out")


def test_a_claim_every_row_refutes_does_not_hold_and_an_old_table_says_less():
    t2 = table2()  # the Translation Sub-Network worse at t, the FlowNet one worse at r
    t2["translation_subnet"] = runs({d: [(0.30, 0.2), (0.31, 0.3), (0.32, 0.25)]
                                     for d in ("04", "10")})
    t2["flownet_subnet"] = runs({d: [(0.10, 0.5), (0.11, 0.6), (0.12, 0.55)]
                                 for d in ("04", "10")})
    table = claims.claims_table(others(), t2, ["04", "10"])
    line = claims.sentences(table)[1]
    assert line == ("Claim 2, the Translation Sub-Network is better at translation and the "
                    "FlowNet sub-network at orientation (Table II): does not hold here; holds on "
                    "0 of 4; does not hold on 4 (04 t_rel, 04 r_rel, 10 t_rel, 10 r_rel) (drive "
                    "x metric on 04, 10; paired t-test over the seeds; Holm over the 4 rows at "
                    "p < 0.05).")
    old = claims.sentences(table.drop(columns="test"))[1]  # a table written before the tests
    assert old.endswith("(drive x metric, t-test over the seeds at p < 0.05).")
