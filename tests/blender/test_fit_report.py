"""The fit report's units, panel rows and heat map colours (core/report_format.py, no bpy needed)."""

import json

import numpy as np
import pytest

from head_recon.core import report_format


@pytest.mark.parametrize("scale, unit", [(0.000976, 1.0), (0.0102, 10.0), (0.97, 1000.0), (0.0, 1.0)])
def test_scan_unit_is_the_registration_scale_rounded_to_a_power_of_ten(scale, unit):
    assert report_format.scan_unit_mm({"registration": {"scale": scale}}) == unit


def test_heat_map_runs_blue_green_red_and_greys_vertices_without_scan():
    rgba = report_format.heat_map_colours([0.0, 1.0, 2.0, 7.0, 7.0, np.inf], 2.0, fitted=[1, 1, 1, 1, 0, 0])
    assert np.allclose(rgba[:4, :3], [[0, 0, 1], [0, 1, 0], [1, 0, 0], [1, 0, 0]])
    assert np.allclose(rgba[4:], report_format.NO_SCAN_COLOUR)
    assert np.all(rgba[:, 3] == 1.0)
    with pytest.raises(ValueError):
        report_format.heat_map_colours([0.0], 0.0)


def test_report_leads_with_quality_warns_over_target_and_keeps_the_stage_order():
    report = {"seconds": {"register": 0.1, "fine_fit": 0.2, "repair": 0.3}, "total_seconds": 0.6,
              "scan_to_result": {"mean": 0.5, "p95": 1.0, "max": 2.0}, "landmark_residuals": {"a": 0.1, "b": 0.3},
              "flipped_triangles": {"after": 0, "before_repair": 4}, "topology_identical": True}
    rows = report_format.summary(report, unit_mm=10.0)
    assert rows[0] == ("Scan→result", "5.00 mm mean")  # quality first, then the timings
    assert [label for label, _ in report_format.timings(report)] == ["Total", "Register", "Fine fit", "Repair"]
    assert rows[-4:] == report_format.timings(report)
    values = dict(rows)
    assert values["Landmarks"] == "2.00 mm mean" and ("", "3.00 max") in rows
    assert values["Flipped"] == "0 (4 repaired)"
    # In mm the scan is over every distance target; in scan units of 0.1 mm it meets them.
    over = report_format.warnings(report, unit_mm=10.0)
    assert any("Scan→result mean 5.00 mm" in w for w in over) and any("Landmark b is 3.00 mm" in w for w in over)
    assert report_format.warnings(report, unit_mm=0.1) == []
    assert not any(w for _, _, w in report_format.quality(report, unit_mm=0.1))
    report["self_intersections"] = {"after": 2, "before_repair": 9}
    assert "2 self-intersecting faces left after repair" in report_format.warnings(report, unit_mm=0.1)
    data = json.loads(report_format.to_json(report, 10.0, {"scan": "s"}))
    assert list(data["seconds"]) == ["register", "fine_fit", "repair"]
    assert data["scan_unit_mm"] == 10.0 and data["scan"] == "s"


def test_scan_the_head_does_not_follow_is_shown_and_warned_over_a_percent():
    report = {"scan_unfollowed": {"count": 5, "of": 1000, "distance": 5.0}}
    rows = {label: (value, over) for label, value, over in report_format.quality(report, unit_mm=1.0)}
    assert rows["Not followed"] == ("0.5% of the scan > 5 mm", False)
    assert report_format.warnings(report) == []
    report["scan_unfollowed"]["count"] = 120
    rows = {label: (value, over) for label, value, over in report_format.quality(report, unit_mm=1.0)}
    assert rows["Not followed"] == ("12.0% of the scan > 5 mm", True)
    assert report_format.warnings(report) == [
        "12.0% of the scan is over 5 mm from the head (shoulders, hair, props?): leave it out of the fit or crop it"]
    # In scan units of 10 mm (cm), a distance of 0.5 is 5 mm.
    report["scan_unfollowed"]["distance"] = 0.5
    assert "> 5 mm" in dict((l, v) for l, v, _ in report_format.quality(report, unit_mm=10.0))["Not followed"]
    assert report_format.unfollowed({}) is None and report_format.unfollowed({"scan_unfollowed": {"of": 0}}) is None


def test_the_parts_left_out_are_rows_of_the_report():
    report = {"scan_left_out": {"group": "cap", "vertices": 812}, "kept_generic": ["neck", "scalp"]}
    rows = {label: (value, over) for label, value, over in report_format.quality(report)}
    assert rows["Left out"] == ("812 scan vertices ('cap')", False)
    assert rows["Kept generic"] == ("neck, scalp", False)
    assert "Left out" not in {label for label, _, _ in report_format.quality({})}


def test_fit_settings_default_to_the_native_options_and_set_what_is_given():
    from head_recon.core import fit_job, native
    from head_recon.core.errors import InputError
    core = native.module()
    assert repr(fit_job.FitSettings().options()) == repr(core.FitOptions())
    options = fit_job.FitSettings(subdivision_levels=2, mode="cylindrical", max_fit_distance=0.004,
                                  back_of_head_proportion=0.5, pin_key_points=False).options()
    assert (options.subdivide.levels, options.fine_fit.mode, options.fine_fit.max_distance) == (
        2, core.ProjectionMode.cylindrical, 0.004)
    assert options.back_of_head_proportion == 0.5 and options.pin_key_points is False
    assert options.fine_fit_passes == core.FitOptions().fine_fit_passes
    with pytest.raises(InputError, match="Projection mode must be one of .*normal"):
        fit_job.FitSettings(mode="sideways").options()
    defaults = fit_job.native_defaults()
    assert defaults.mode == core.FitOptions().fine_fit.mode.name
    assert defaults.max_fit_distance == core.FitOptions().fine_fit.max_distance
    assert repr(defaults.options()) == repr(core.FitOptions())
