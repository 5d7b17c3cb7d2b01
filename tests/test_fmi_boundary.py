"""The FMI 2.0 contract at the boundary of both FMUs (the front in fmu_src/fmi/front).

Each scenario of tests/support/fmi_probe.py runs in a process of its own, through
ctypes, so that a crash is seen as the child's exit status; the assertions
give the exact FMI status expected (0 OK, 1 Warning, 2 Discard, 3 Error,
4 Fatal) and check that the process survived and the instance went on.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from fmpy import read_model_description

pytestmark = pytest.mark.integration

HERE = Path(__file__).parent
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


def probe(fmu: Path, scenario: str, other: Path | None = None) -> dict:
    args = [sys.executable, str(HERE / "support" / "fmi_probe.py"), str(fmu), scenario]
    if other is not None:
        args.append(str(other))
    done = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, f"the host process ended with {done.returncode}:\n{done.stderr[-3000:]}"
    assert done.stderr == "", done.stderr[-3000:]  # nothing on the host's stderr
    return json.loads(done.stdout.splitlines()[-1])


@pytest.fixture(scope="module", params=["Bicycle", "Rider"])
def fmu(request, fmus) -> Path:
    return fmus[request.param]


@pytest.fixture(scope="module")
def bicycle(fmus) -> Path:
    return fmus["Bicycle"]


@pytest.fixture(scope="module")
def rider(fmus) -> Path:
    return fmus["Rider"]


# -- 3. calling sequence -------------------------------------------------------------------------
@pytest.mark.parametrize(("scenario", "function", "state"), [
    ("exit_without_enter", "fmi2ExitInitializationMode", "Instantiated"),
    ("enter_twice", "fmi2EnterInitializationMode", "Initialization Mode"),
    ("exit_twice", "fmi2ExitInitializationMode", "Step Complete"),
    ("setup_after_initialization", "fmi2SetupExperiment", "Step Complete"),
    ("step_after_terminate", "fmi2DoStep", "Terminated"),
    ("exit_after_stepping", "fmi2ExitInitializationMode", "Step Complete"),
])
def test_illegal_call_is_an_error_naming_function_and_state(fmu, scenario, function, state):
    r = probe(fmu, scenario)
    assert r["status"] == ERROR
    assert r["errors"] == [f"{function} is not allowed in state {state}"]
    if "then" in r:  # the refused call changed nothing: the instance goes on as before
        assert r["then"] in (OK, [OK, OK, OK])


def test_second_exit_does_not_restart_the_run(bicycle):
    r = probe(bicycle, "exit_after_stepping")
    assert r["then"] == OK  # at t = 0.1, where it was
    assert r["from_zero"] == ERROR  # not at t = 0


def test_fixed_parameters_and_start_values_cannot_be_set_after_initialization(fmu):
    r = probe(fmu, "set_after_initialization")
    assert r["status"] == ERROR and r["status_start"] == ERROR
    assert r["read_back"] == r["before"]
    assert any("mB is a fixed parameter and cannot be set in state Step Complete" in e for e in r["errors"])


def test_refused_parameter_is_not_applied_by_a_state_restore(bicycle):
    r = probe(bicycle, "parameter_not_applied_by_state_restore")
    assert r["refused"] == ERROR and r["restored"] == OK
    assert r["energy_after"] == r["energy_before"] and r["mB"] == 85.0


def test_an_output_cannot_be_set(fmu):
    r = probe(fmu, "set_output")
    assert r["status"] == ERROR and r["then"] == OK
    assert r["errors"][0].endswith("is an output and cannot be set")


def test_stepping_on_after_a_fall_is_refused(bicycle):
    r = probe(bicycle, "step_after_discard")
    assert r["last"] == DISCARD and r["terminated"] == 1
    assert r["after"] == ERROR and r["errors"] == ["fmi2DoStep is not allowed in state Step Failed"]
    assert r["terminate"] == OK  # Step Failed -> Terminated is allowed


def test_out_of_range_integer_is_refused_at_initialization_and_fixed_after(rider):
    r = probe(rider, "maneuver_out_of_range")
    assert r["status"] == ERROR
    assert r["errors"] == ["fmi2ExitInitializationMode: maneuver = 99 is above its maximum 3"]
    assert r["then"] == OK  # corrected, the same instance initializes
    assert r["after_init"] == ERROR


# -- 4. fmi2Error is reachable ----------------------------------------------------------------------
def test_unknown_reference_and_wrong_type_are_errors_and_the_instance_goes_on(fmu):
    r = probe(fmu, "unknown_reference_and_wrong_type")
    assert (r["unknown"], r["real_as_integer"], r["integer_as_real"]) == (ERROR, ERROR, ERROR)
    assert r["errors"][0] == "fmi2GetReal: unknown value reference 9999"
    assert "is a Real, not an Integer" in r["errors"][1]
    assert r["then"] == OK and r["read"] == OK


# -- 5. pointers -----------------------------------------------------------------------------------
def test_freed_never_issued_and_null_instances(fmu):
    r = probe(fmu, "bad_instance_pointers")
    assert r == {"freed": ERROR, "never": ERROR, "null": ERROR, "again": OK}


def test_freed_arbitrary_and_null_fmu_states(fmu):
    r = probe(fmu, "bad_state_pointers")
    assert r["first_free"] == OK
    assert r["free_null"] == OK  # FMI 2.0: freeing NULL is ignored
    for case in ("second_free", "set_freed", "set_null", "set_arbitrary", "size_null", "serialize_null",
                 "other_instance"):
        assert r[case] == ERROR, case
    assert r["then"] == OK


# -- 6. instantiate ----------------------------------------------------------------------------------
def test_instantiate_checks_guid_type_and_resources(fmu):
    r = probe(fmu, "instantiate_checks")
    for case, words in {"wrong_guid": "is not this FMU's GUID", "empty_guid": "is not this FMU's GUID",
                        "model_exchange": "co-simulation FMU only", "bad_uri": "is not a file: URI",
                        "missing_folder": "is not this FMU's resources folder"}.items():
        assert r[case]["null"], case
        assert len(r[case]["messages"]) == 1 and words in r[case]["messages"][0], (case, r[case])
    assert r["valid"]


def test_resources_in_a_folder_with_reserved_characters(fmu):
    r = probe(fmu, "folder_with_equals_sign")
    assert "%3D" in r["uri"] and "%20" in r["uri"] and "%25" in r["uri"]
    assert r["step"] == OK and r["errors"] == []


# -- 7. logging --------------------------------------------------------------------------------------
def test_errors_reach_the_logger_with_logging_off_and_unknown_categories_are_refused(fmu):
    r = probe(fmu, "logging_off_still_reports_errors")
    assert r["status"] == ERROR and r["errors"][0] == "fmi2ExitInitializationMode is not allowed in state " \
                                                      "Instantiated"
    assert r["unknown"] == ERROR and "logNoSuchCategory" in r["unknown_errors"][0]
    assert r["later"] == ERROR and r["later_errors"]  # still reported after the refused call
    assert r["known"] == OK


def test_model_descriptions_declare_the_log_categories(fmu):
    md = read_model_description(str(fmu))
    assert {c.name for c in md.logCategories} >= {"logStatusWarning", "logStatusDiscard", "logStatusError",
                                                  "logStatusFatal", "logAll"}


# -- 8. time -------------------------------------------------------------------------------------------
def test_last_successful_time_is_the_fall_instant(bicycle):
    r = probe(bicycle, "step_after_discard")
    fall = float(r["fall"][0].rsplit("at t = ", 1)[1].split()[0])
    k = r["steps"] - 1
    assert k * 0.01 < r["last_successful_time"] < (k + 1) * 0.01
    assert r["last_successful_time"] == pytest.approx(fall, abs=1e-9)


def test_non_finite_start_and_steps_below_the_time_resolution_are_refused(fmu):
    r = probe(fmu, "time_resolution")
    assert r["nan_start"] == ERROR and r["inf_start"] == ERROR and r["init"] == [OK, OK, OK]
    assert r["tiny"] == ERROR
    assert r["tiny_errors"] == ["fmi2DoStep: communicationStepSize = 0.01 s is below the resolution of the "
                                "time at t = 1000000000000000.0 s (t + h == t)"]


# -- 9. FMU state integrity --------------------------------------------------------------------------
def test_serialized_states_carry_format_guid_and_checksum(fmu):
    r = probe(fmu, "state_integrity")
    assert r["header"] == ["BFMUSTAT", 1, r["guid"]]
    assert r["valid"] == {"status": OK, "errors": [], "set": OK}
    for case, words in {"flipped": "checksum does not match", "truncated": "length does not match",
                        "empty": "too short", "other_guid": "another FMU", "nan_time": "time is not finite",
                        "garbage": "not a serialized state"}.items():
        assert r[case]["status"] == ERROR, case
        assert words in r[case]["errors"][0], (case, r[case])


def test_states_that_are_no_state_of_the_bicycle_are_refused(bicycle):
    r = probe(bicycle, "invalid_state_content")
    for case, words in {"roll_beyond_limit": "roll = 3.0 rad lies beyond rollLimit",
                        "roll_nan": "roll = nan is not finite",
                        "derivative_mismatch": "stored derivative does not match"}.items():
        assert r[case]["deserialize"] == OK and r[case]["set"] == ERROR, case
        assert words in r[case]["errors"][0], (case, r[case])
        assert r[case]["roll_after"] == r["roll"]  # the instance kept its own state
    # a content time that is not the header's: refused as soon as it is read
    assert r["time_nan"]["deserialize"] == ERROR
    assert "its header says t = 0.09999999999999999 s, its content t = nan s" in r["time_nan"]["errors"][0]
    assert r["time_nan"]["roll_after"] == r["roll"]
    assert r["moved_x"]["set"] == OK  # a translated bicycle is a valid state
    assert r["then"] == OK


def test_a_state_of_the_other_fmu_is_refused(bicycle, rider):
    for mine, theirs in ((bicycle, rider), (rider, bicycle)):
        r = probe(mine, "state_of_another_fmu", theirs)
        assert r["status"] == ERROR and "another FMU" in r["errors"][0] and r["then"] == OK


# -- 10. non-finite inputs --------------------------------------------------------------------------
def test_non_finite_inputs_are_refused_and_the_previous_value_stays(fmu):
    r = probe(fmu, "non_finite_input")
    assert (r["nan"], r["inf"], r["-inf"]) == (ERROR, ERROR, ERROR)
    assert r["value"] == 0.125 and r["then"] == OK
    assert all("refused: values must be finite" in e for e in r["errors"])


def test_python_warnings_inside_a_slave_go_to_the_fmi_log(capfd):
    from bicycle_fmi.slave import FmiSlave
    from pythonfmu.enums import Fmi2Status

    class Noisy(FmiSlave):
        def initial_dependencies(self):
            return {}

        def step(self, current_time, step_size):
            import numpy as np
            return bool(np.float64(1.0) / np.float64(0.0) > 0)

        def current_time(self):
            return 0.0

    with warnings.catch_warnings():
        warnings.simplefilter("default")  # the interpreter's default: shown once per place
        slave = Noisy(instance_name="noisy")
        assert slave.do_step(0.0, 0.1) is True
    logged = [(m.status, m.msg) for m in slave.log_queue]
    assert (Fmi2Status.warning, "RuntimeWarning: divide by zero encountered in scalar divide") in logged
    assert capfd.readouterr().err == ""


# -- 11. refused values name the variable -------------------------------------------------------------
def test_out_of_range_values_are_refused_naming_the_variable(bicycle, rider):
    r = probe(bicycle, "refused_values_name_the_variable")
    assert r["tolerance=5e-324"]["errors"] == ["fmi2ExitInitializationMode: tolerance = 5e-324 is below its "
                                               "minimum 1e-14"]
    assert r["tolerance=0.5"]["errors"] == ["fmi2ExitInitializationMode: tolerance = 0.5 is above its "
                                            "maximum 0.01"]
    assert "roll_start = 2.0 is above its maximum" in r["roll_start=2.0"]["errors"][0]
    assert r["setup_tolerance"]["status"] == ERROR
    assert "tolerance = 1e-300 lies outside the range" in r["setup_tolerance"]["errors"][0]
    assert all(case["exit"] == ERROR for key, case in r.items() if key != "setup_tolerance")
    r = probe(rider, "refused_values_name_the_variable")
    assert r["lqrRollScale=1e-300"]["errors"] == ["fmi2ExitInitializationMode: lqrRollScale = 1e-300 is "
                                                  "below its minimum 1e-06"]
    assert "lqrTorqueScale = 1e+300 is above its maximum" in r["lqrTorqueScale=1e+300"]["errors"][0]
    assert "maxRollReference = 5.0 is above its maximum 1.2" in r["maxRollReference=5.0"]["errors"][0]
    assert all(case["exit"] == ERROR for case in r.values())
