# Shared definitions: scenario lists, code inputs and input functions.
from nonred.config import figure_scenarios, paper_scenarios, parse_axes, parse_post
from nonred.config import DIFFUSE_FIGURES, diffuse_params, diffuse_scenarios, track_params
from nonred.names import SNAPSHOT_AXES_PATTERN, parse_field
from nonred.workflow.code import code_inputs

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
    spec = diffuse_params(config, wildcards.diffuse)
    extra = [spec["path"]] if spec["model"] == "file" else []
    return code_of("diffuse_sky.py") + extra


def diffuse_input(wildcards):
    """The diffuse sky file a vis stem needs (``_diffuse-{name}``), or nothing."""
    name = parse_axes(wildcards.axes, config)["diffuse"]
    return [] if name == "none" else [R(f"sky/diffuse-{name}.nc")]


def uvbeam_input(wildcards):
    """The beam file of a ``uvbeam`` scenario (config ``beam.uvbeam_file``), or nothing for the other beams."""
    if wildcards.beam != "uvbeam":
        return []
    path = config["beam"].get("uvbeam_file")
    if not path:
        raise ValueError("beam uvbeam needs config beam.uvbeam_file, the path of a beam file pyuvdata's UVBeam reads")
    return [path]


def signal_inputs(wildcards):
    extra = [config["signal"]["path"]] if config["signal"]["source"] == "table" else []
    return code_of("eor_signal.py") + extra


from nonred.figures import FIGURE, FIGURES, SCENARIO_KINDS, figure_names


def _files(kind, scenarios):
    """The files of one kind of the scenarios, in order, each once (the cuts of one scenario share a vis file)."""
    if kind == "vis":
        return list(dict.fromkeys(R(f"vis/{sc.vis_stem}.nc") for sc in scenarios))
    stems = (sc.cal_stem if kind == "cal" else sc.stem for sc in scenarios)
    return list(dict.fromkeys(R(f"{kind}/{stem}.nc") for stem in stems))


SIGNAL = [R("signal/eor21.nc")]
#: The files of the input kinds that are not a figure's scenarios' (nonred.figures.KINDS).
_FIXED_INPUTS = {
    "layout": [R("layout/hera.nc")],
    "signal": SIGNAL,
    "window": [R("study/window.csv")],
    "optimum": [R("study/optimum.csv")],
}


def figure_inputs(fig):
    """The inputs of figure ``fig``'s rule (a nonred.figures.Figure): kind -> files, in its order of kinds.

    The vis, cal and pspec files are those of the figure's scenarios (``figure_scenarios(config)[fig.key]``).
    """
    return {k: _files(k, FIGS[fig.key]) if k in SCENARIO_KINDS else _FIXED_INPUTS[k] for k in fig.inputs}


#: Inputs of the figure rules of figures.smk (every target but the study's): figure -> kind -> files.
FIGURE_INPUTS = {fig.name: figure_inputs(fig) for fig in FIGURES if fig.target != "study"}
#: The figures of each target (nonred.figures): the default target's (the paper's), the diffuse sky's
#: (target `diffuse`) and the poly beam's (target `poly`).
PAPER_FIGURES = figure_names("all")
DIFFUSE_FIGURE_NAMES = figure_names("diffuse")
POLY_FIGURES = figure_names("poly")


def _gain_scenarios():
    """Fiducial-error calibrations whose gains Figs. 3 and 10 draw, for every seed."""
    found = set()
    for seed in config["seeds"]:
        figs = figure_scenarios(config, seed=int(seed))
        found.update(figs["fig03"] + figs["fig10"])
    return sorted(found)


GAIN_SCENARIOS = _gain_scenarios()


def axis_params(wildcards):
    """The values of the axes beyond the paper for a scenario's ``{axes}`` wildcard (rule params)."""
    axes = parse_axes(wildcards.axes, config)
    noise = None
    if axes["noise"] != "none":
        noise = {"name": axes["noise"], "sefd_jy": float(config["noise"]["sefd_jy"]),
                 "integration_s": float(config["noise"]["levels"][axes["noise"]])}
    structure = None
    if axes["gains"] != "smooth":
        structure = {"name": axes["gains"], **config["gain_structures"][axes["gains"]]}
    diffuse = None if axes["diffuse"] == "none" else diffuse_params(config, axes["diffuse"])
    out = {"noise": noise, "field": axes["field"], "gains": structure, "diffuse": diffuse}
    if axes["track"] != "none":  # a time track (rule study_track); a snapshot's params are as before tracks
        out["track"] = track_params(config, axes["track"])
    return out


def export_field(wildcards):
    """The scenario's field: zenith RA from its ``{axes}`` (the paper's by default) and the latitude."""
    return {"ra0_deg": parse_field(axis_params(wildcards)["field"]), "lat_deg": config["sky"]["lat_deg"]}


def smoother_params(name):
    """The configured frequency smoother ``name`` (config ``smoothing``), with its name."""
    try:
        spec = config["smoothing"][name]
    except KeyError:
        raise ValueError(f"smoothing {name!r} is not defined under config 'smoothing'") from None
    return {"name": name, **spec}


def post_params(wildcards):
    """What was done after the gain solve, as rule params -- the smoother and the delay filter, or None each."""
    post = parse_post(wildcards.calaxes, wildcards.psaxes)
    smoothing = None if post["smoothing"] == "none" else smoother_params(post["smoothing"])
    filt = None
    if post["filter"] != "none":
        try:
            filt = {"name": post["filter"], **config["filters"][post["filter"]]}
        except KeyError:
            raise ValueError(f"filter {post['filter']!r} is not defined under config 'filters'") from None
    return {"smoothing": smoothing, "filter": filt}
