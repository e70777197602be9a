"""What ``rotorjax run-up`` writes after the run: summary.json's content and the figures
(waterfalls, Sub 1/2/3, order tracks; for a decoupled or coupled run the housing
response, its resonance peaks and figures)."""

import numpy as np

from rotorjax.cli.application import say
from rotorjax.dynamics.coupling import Coupling


def summary_and_figures(result, out, coupling: Coupling | str, housing, model) -> dict:
    """summary.json's content and the figures; what exists is always summarised, also
    when the run stopped too early for the analyses (``analysis_error`` says why)."""
    import rotorjax as rj
    from rotorjax.analysis.subsync import classify_subsynchronous
    from rotorjax.analysis.summary import runup_summary

    coupling = Coupling.parse(coupling)
    info = result.attr("run_info") if "run_info" in result.data.attrs else {}
    try:
        say("analysis: waterfalls and Sub 1/2/3")
        subsync = classify_subsynchronous(result)
        summary = runup_summary(result, subsync)
        summary["coupling"] = coupling.value
        response, modes_hz = None, ()
        if coupling.uses_housing:
            from rotorjax.analysis.housing_summary import housing_analysis, housing_summary

            say("housing response: " + ("the recorded shell forces drive the housing"
                                        if coupling is Coupling.DECOUPLED
                                        else "from the coupled run") + ", resonance peaks")
            response, labels, resonances = housing_analysis(
                result, housing, model.housing, subsync, coupling)
            modes_hz = labels.frequencies_hz
            summary |= housing_summary(response, resonances)
            say("figures: housing_shells.png, housing_probes.png")
            # kept for listen / export / plots (coupled: in runup.h5)
            if coupling is Coupling.DECOUPLED:
                from rotorjax.io.housing_file import HOUSING_FILE, write_housing_response

                write_housing_response(response, out / HOUSING_FILE)
            response.plot(out / "housing_shells.png")
            if response.probe_names:
                response.plot(out / "housing_probes.png", kind="probes")
        say("figures: runup.png, subsynchronous.png, orders.png")
        rj.plot_runup(result, out / "runup.png")
        subsync.plot(out / "subsynchronous.png")
        summary |= _order_tracks(result, subsync, response, modes_hz, out / "orders.png")
    except Exception as error:  # noqa: BLE001 -- a run too short or broken to analyse
        data = result.data
        speed = data["speed_hz"].values
        summary = {
            "rotorjax_version": rj.__version__, "status": result.status,
            "message": info.get("message", ""), "coupling": coupling.value,
            "n_samples": int(data.sizes["time"]),
            "t_end_s": float(data["time"].values[-1]) if data.sizes["time"] else None,
            "speed_hz_max": float(np.nanmax(speed)) if speed.size else None,
            "n_steps": info.get("num_steps"), "n_rejected_steps": info.get("num_rejected"),
            "analysis_error": f"{type(error).__name__}: {error}",
        }
    return summary


def _order_tracks(result, subsync, response, modes_hz, path) -> dict:
    """summary.json's ``order_tracks`` and their figure at ``path``; where they cannot be
    computed, ``order_tracks_error`` says why and the rest of the summary stays."""
    import rotorjax as rj

    try:
        tracks = rj.order_tracks(result, subsync, response, housing_modes_hz=modes_hz)
        tracks.plot(path, waterfall=rj.waterfall(result, "probe_disp"))
    except Exception as error:  # noqa: BLE001 -- e.g. a run with no whirl channel to read
        return {"order_tracks_error": f"{type(error).__name__}: {error}"}
    return {"order_tracks": tracks.as_dict()}
