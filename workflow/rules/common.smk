# Shared definitions: scenario lists, code inputs and input functions.
from nonred.config import figure_scenarios, paper_scenarios, parse_axes, parse_post
from nonred.config import DIFFUSE_FIGURES, diffuse_scenarios
from nonred.names import SNAPSHOT_AXES_PATTERN, parse_field
from nonred.settings import RULE_MEM_MB, as_params, read_settings
from nonred.workflow.code import code_inputs

#: The config's definitions, read and checked once (nonred.settings); rule params are the plain forms
#: (as_params) of the definitions each job's wildcards name, so that a definition no job uses reruns nothing.
SETTINGS = read_settings(config)
BAND = as_params(SETTINGS.band)

# Where this run writes: results/ (the default run) or, with `--config run=NAME` (or `run:` in an
# overlay), results/runs/NAME/, logs and benchmarks included, so that named runs sit side by side.
RUN = str(config.get("run") or "")
RESULTS = f"results/runs/{RUN}" if RUN else "results"


def R(path):
    """The path of a result of this run: ``{RESULTS}/{path}``."""
    return f"{RESULTS}/{path}"


SRC = Path(workflow.basedir) / "src" / "nonred"
SCRIPTS = Path(workflow.basedir) / "workflow" / "scripts"
FIGS = figure_scenarios(config)
SCENARIOS = paper_scenarios(config)


def code_of(script):
    """The package files rule script ``script`` runs, read from its imports (a change to one reruns the rule).

    The transitive closure within the package of the script's imports (:func:`nonred.workflow.code.code_inputs`),
    never a hand-typed list.
    """
    return code_inputs(SCRIPTS / script, SRC)


def sky_inputs(wildcards):
    extra = [config["sky"]["path"]] if config["sky"]["source"] == "file" else []
    return code_of("sky.py") + extra


def diffuse_sky_inputs(wildcards):
    """Code of the diffuse sky, and the user's map for a ``file`` model."""
    sky = SETTINGS.diffuse_sky(wildcards.diffuse)
    extra = [sky.path] if sky is not None and sky.model == "file" else []
    return code_of("diffuse_sky.py") + extra


def diffuse_input(wildcards):
    """The diffuse sky file a vis stem needs (``_diffuse-{name}``), or nothing."""
    name = parse_axes(wildcards.axes, config)["diffuse"]
    return [] if name == "none" else [R(f"sky/diffuse-{name}.nc")]


def uvbeam_input(wildcards):
    """The beam file of a ``uvbeam`` scenario (config ``beam.uvbeam_file``), or nothing for the other beams."""
    if wildcards.beam != "uvbeam":
        return []
    path = SETTINGS.beam.uvbeam_file
    if not path:
        raise ValueError("beam uvbeam needs config beam.uvbeam_file, the path of a beam file pyuvdata's UVBeam reads")
    return [path]


def signal_inputs(wildcards):
    extra = [config["signal"]["path"]] if config["signal"]["source"] == "table" else []
    return code_of("eor_signal.py") + extra


def _files(kind, scenarios):
    """The files of one kind of the scenarios, in order, each once (the cuts of one scenario share a vis file)."""
    if kind == "vis":
        return list(dict.fromkeys(R(f"vis/{sc.vis_stem}.nc") for sc in scenarios))
    stems = (sc.cal_stem if kind == "cal" else sc.stem for sc in scenarios)
    return list(dict.fromkeys(R(f"{kind}/{stem}.nc") for stem in stems))


SIGNAL = [R("signal/eor21.nc")]
#: Inputs of the paper's figure rules: figure -> kind -> files, every list
#: named in nonred.config.figure_scenarios (no list positions).
FIGURE_INPUTS = {
    "fig01_layout": {"layout": [R("layout/hera.nc")]},
    "fig02_redundancy_scatter": {"vis": _files("vis", FIGS["fig02"])},
    "fig03_gain_errors_arrays": {"vis": _files("vis", FIGS["fig03"]), "cal": _files("cal", FIGS["fig03"])},
    "fig04_beams": {"pspec": _files("pspec", FIGS["fig04"]), "signal": SIGNAL},
    "fig05_signal": {"pspec": _files("pspec", FIGS["fig05"]), "signal": SIGNAL},
    "fig06_fiducial": {"pspec": _files("pspec", FIGS["fig06"]), "signal": SIGNAL},
    "fig07_error_grid": {"pspec": _files("pspec", FIGS["fig07"]), "signal": SIGNAL},
    "fig08_array_sizes": {"pspec": _files("pspec", FIGS["fig08"]), "signal": SIGNAL},
    "fig09_redundancy": {"layout": [R("layout/hera.nc")]},
    "fig10_gain_errors_cutoffs": {"vis": _files("vis", FIGS["fig10"]), "cal": _files("cal", FIGS["fig10"])},
    "fig11_cutoffs": {"pspec": _files("pspec", FIGS["fig11"]), "signal": SIGNAL},
    "fig12_cutoff_comparison": {"pspec": _files("pspec", FIGS["fig12"]), "signal": SIGNAL},
    # beyond the paper: Figs. 6 and 11 on GLEAM plus the diffuse sky (target `diffuse`, not `all`)
    "fig06d_fiducial_diffuse": {"pspec": _files("pspec", FIGS["fig06d"]), "signal": SIGNAL},
    "fig11d_cutoffs_diffuse": {"pspec": _files("pspec", FIGS["fig11d"]), "signal": SIGNAL},
    # beyond the paper: the poly beam's perturbations (target `poly`, not in `all`)
    "fig02p_redundancy_scatter_poly": {"vis": _files("vis", FIGS["fig02p"])},
    "fig07p_error_grid_poly": {"pspec": _files("pspec", FIGS["fig07p"]), "signal": SIGNAL},
}
#: Figures of FIGURE_INPUTS that the default target leaves out: the diffuse sky's (target `diffuse`) and the
#: poly beam's (target `poly`).
DIFFUSE_FIGURE_NAMES = [n for n in FIGURE_INPUTS if n.split("_")[0] in DIFFUSE_FIGURES]
POLY_FIGURES = ["fig02p_redundancy_scatter_poly", "fig07p_error_grid_poly"]
#: The figures of the default target (the paper's).
PAPER_FIGURES = [n for n in FIGURE_INPUTS if n not in DIFFUSE_FIGURE_NAMES and n not in POLY_FIGURES]


def _gain_scenarios():
    """Fiducial-error calibrations whose gains Figs. 3 and 10 draw, for every seed."""
    found = set()
    for seed in config["seeds"]:
        figs = figure_scenarios(config, seed=int(seed))
        found.update(figs["fig03"] + figs["fig10"])
    return sorted(found)


GAIN_SCENARIOS = _gain_scenarios()


def axis_params(wildcards):
    """The axes beyond the paper a scenario's ``{axes}`` names, as rule params (plain forms of nonred.settings).

    ``noise`` (a NoiseLevel), ``gains`` (a GainStructure), ``diffuse`` (a DiffuseSky): None at the paper's value;
    ``field``; ``track`` (a Track) for a time track only.
    """
    axes = parse_axes(wildcards.axes, config)
    out = {
        "noise": as_params(SETTINGS.noise_level(axes["noise"])),
        "field": axes["field"],
        "gains": as_params(SETTINGS.gain_structure(axes["gains"])),
        "diffuse": as_params(SETTINGS.diffuse_sky(axes["diffuse"])),
    }
    if axes["track"] != "none":  # a time track (rule study_rows); a snapshot's params are as before tracks
        out["track"] = as_params(SETTINGS.track(axes["track"]))
    return out


def instrument_params(wildcards):
    """What a simulating job draws its antennas and gains from: its ``{errors}``'s sigmas for its beam, the beam
    model (without the beam file, an input), the gain model, the outlier antenna (None unless its sigmas turn it
    on) and the latitude (nonred.workflow.pipeline.draw_instrument)."""
    sigmas = SETTINGS.sigmas(wildcards.errors, wildcards.beam)
    return {
        "sigmas": sigmas,
        "beam": as_params(SETTINGS.beam.simulation()),
        "gains": as_params(SETTINGS.gains),
        "outlier": as_params(SETTINGS.outlier_for(sigmas)),
        "lat_deg": SETTINGS.lat_deg,
    }


def export_field(wildcards):
    """The scenario's field: zenith RA from its ``{axes}`` (the paper's by default) and the latitude."""
    return {"ra0_deg": parse_field(axis_params(wildcards)["field"]), "lat_deg": SETTINGS.lat_deg}


def post_params(wildcards):
    """What was done after the gain solve, as rule params -- the smoother and the delay filter (checked on the
    job's array), or None each."""
    post = parse_post(wildcards.calaxes, wildcards.psaxes)
    return {
        "smoothing": as_params(SETTINGS.smoother(post["smoothing"])),
        "filter": as_params(SETTINGS.delay_filter(post["filter"], wildcards.array)),
    }
