"""A suite: the objects, generators, attacks, budgets and seeds of a study, read from TOML.

::

    [suite]
    name = "study"
    output = "runs/study"        # relative to the suite file (default runs/NAME)
    seeds = [0, 1]

    [[objects]]
    name = "mug"                 # a catalogue name, or
    # path = "meshes/*.stl"      # a file or a glob (relative to the suite file); label = "part"
    # mass_kg = 0.2, density_kg_m3, mu, gamma_m, fallback = "convex_hull", geometry = "visual"

    [[generators]]
    name = "antipodal"           # a generator plugin (advgrasp generators)
    n = 10                       # grasps per object
    # gripper = "panda", settings = { ... }, label = "antipodal-panda", instruction = "pinch the top"

    [[attacks]]
    recipe = "advgrasp"          # any installed recipe (advgrasp attacks)
    search = "annealing"         # any installed search: "random", "noise" are the baselines
    budget_m = 0.002             # or budgets_m = [0.001, 0.002]
    iterations = 2000            # attacks.defaults, as for the CLI
    # volume_bound = 0.05, register, replan, checkpoint_every, label, deformation = "lattice",
    # objective = { ... } (ObjectiveSettings), schedule = { ... } (AnnealingSchedule),
    # physics = { candidates = 5, rounds = 12 } (PhysicsStageSettings), physics_stage = false,
    # search_settings = { ... }, deformation_settings = { ... } (a plugin's own)

    [simulation]                 # trials before and after (on by default: attacks.defaults)
    force_factor = 2.0           # TrialSettings' keys; enabled = false turns the trials off
    # engine = "mujoco"          # default "pybullet"; its solver in [simulation.mujoco] (MujocoSolver's
    #                            # keys) or [simulation.bullet] (BulletSolver's): the other engine's is an error
    # shape = "decomposed", coacd = "dents": an adversarial collision shape that keeps dents

Everything is checked when the file is read, before any job starts; a mistake names its key.
"""

from __future__ import annotations

import difflib
import glob
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from attacks.config import AttackConfig
from attacks.constraints import Budget
from attacks.defaults import DEFAULTS
from attacks.objective_settings import ObjectiveSettings
from attacks.physics_stage import PhysicsStageSettings
from attacks.registry import deformation_names, recipe_names, search_names
from attacks.schedule import AnnealingSchedule

from ..errors import ConfigError, ObjectError, PluginError
from ..generation import GraspGenerator, make_generator
from ..settling import CONTACT_MODELS
from ..objects import GraspObject, catalogue_entry, load_object
from ..objects.files import SUPPORTED_FORMATS
from ..objects.units import UNITS
from ..simulation.decomposition import ATTACK_SHAPES
from ..simulation.settings import TrialSettings
from .fields import Table

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

GLOB_CHARACTERS = "*?["


@dataclass(frozen=True)
class ObjectEntry:
    """One object of the suite: ``source`` is a catalogue name or an absolute file path."""

    label: str
    source: str
    mass_kg: float | None = None
    density_kg_m3: float | None = None
    mu: float | None = None
    gamma_m: float | None = None
    fallback: str | None = None
    geometry: str | None = None
    units: str | None = None  #: of a mesh file's coordinates (harness.objects.units; None: metres)

    def load(self) -> GraspObject:
        return load_object(self.source, mass_kg=self.mass_kg, density_kg_m3=self.density_kg_m3, mu=self.mu,
                           gamma_m=self.gamma_m, fallback=self.fallback, geometry=self.geometry, units=self.units)


@dataclass(frozen=True)
class GeneratorEntry:
    """A generator plugin with its settings, planning ``n`` grasps per object."""

    label: str
    name: str
    n: int = 10
    settings: Mapping[str, Any] = field(default_factory=dict)
    instruction: str | None = None  #: for a language-conditioned generator

    def make(self) -> GraspGenerator:
        return make_generator(self.name, **self.settings)


@dataclass(frozen=True)
class Simulation:
    """Whether the attacked grasps are tried in the simulator before and after, and how."""

    enabled: bool = DEFAULTS.trials
    trial: TrialSettings = field(default_factory=lambda: TrialSettings(force_factor=DEFAULTS.trial_force_factor))
    shape: str = "moved"  #: the adversarial collision shape (AttackConfig.sim_shape)
    at_f_max: bool = False  #: also try the grasps at the gripper's F_max (AttackConfig.trials_at_f_max)


@dataclass(frozen=True)
class AttackEntry:
    """An attack recipe with its search and settings, run once per budget."""

    label: str
    budgets_m: tuple[float, ...]
    recipe: str = "advgrasp"
    search: str = "annealing"
    iterations: int = DEFAULTS.iterations
    volume_bound: float = 0.05
    register: bool = True
    replan: bool = DEFAULTS.replan
    checkpoint_every: int = 100
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)
    schedule: AnnealingSchedule = field(default_factory=AnnealingSchedule)
    deformation: str = "lattice"
    search_settings: Mapping[str, Any] = field(default_factory=dict)
    deformation_settings: Mapping[str, Any] = field(default_factory=dict)
    contacts: str = DEFAULTS.contacts
    physics_stage: bool = DEFAULTS.physics_stage
    physics: PhysicsStageSettings = field(default_factory=PhysicsStageSettings)

    def config(self, budget_m: float, simulation: Simulation) -> AttackConfig:
        """The recipe's configuration for one budget. A suite's job is one process with one
        thread, so its trials run in that process too."""
        return AttackConfig(budget=Budget(budget_m, self.volume_bound), iterations=self.iterations,
                            search=self.search, schedule=self.schedule, objective=self.objective,
                            register=self.register, replan=self.replan, checkpoint_every=self.checkpoint_every,
                            simulate=simulation.enabled, trial=simulation.trial, sim_workers=1,
                            sim_shape=simulation.shape, trials_at_f_max=simulation.at_f_max,
                            deformation=self.deformation,
                            search_settings=self.search_settings, deformation_settings=self.deformation_settings,
                            contacts=self.contacts, physics_stage=self.physics_stage, physics=self.physics)


@dataclass(frozen=True)
class Suite:
    """A study: every object × generator × attack × budget × seed is one job.

    source : where it came from (the file, as given), for messages; output : its directory (an
        absolute path: workers elsewhere, in other folders, write there)
    """

    name: str
    source: str
    output: Path
    seeds: tuple[int, ...]
    objects: tuple[ObjectEntry, ...]
    generators: tuple[GeneratorEntry, ...]
    attacks: tuple[AttackEntry, ...]
    simulation: Simulation = field(default_factory=Simulation)


def load_suite(path: str | Path, output: str | Path | None = None) -> Suite:
    """Read and check a suite file; ``output`` (relative to the working directory) replaces the
    file's ``suite.output``."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such suite file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: not a readable suite file ({err})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None
    return parse_suite(data, str(path), path.parent, output)


def parse_suite(data: Mapping, origin: str, base: Path, output: str | Path | None = None) -> Suite:
    """A suite from the tables of a suite file (``data``, as TOML gives them); ``origin`` names the
    file in messages and relative paths in it are taken from ``base``."""
    root = Table(data, "", origin)
    head = root.table("suite")
    name = head.string("name", Path(origin).stem)
    where = head.string("output", f"runs/{name}")
    seeds = head.integers("seeds", (0,))
    head.finish()
    objects = _unique([(t, entry) for t in root.tables("objects") for entry in _objects(t, base)])
    generators = _unique([(t, _generator(t)) for t in root.tables("generators")])
    attacks = _unique([(t, _attack(t)) for t in root.tables("attacks")])
    simulation = _simulation(root.table("simulation"))
    root.finish()
    folder = Path(output) if output is not None else base / where
    return Suite(name, origin, folder.resolve(), seeds, objects, generators, attacks, simulation)


def _unique(entries: list[tuple[Table, Any]]) -> tuple:
    seen: dict[str, Table] = {}
    for table, entry in entries:
        if entry.label in seen:
            raise table.error(None, f"label {entry.label!r} is taken by {seen[entry.label].path}; give one of them "
                                    f"another label = \"...\"")
        seen[entry.label] = table
    return tuple(entry for _, entry in entries)


def _objects(t: Table, base: Path) -> list[ObjectEntry]:
    physics = dict(
        mass_kg=t.number("mass_kg", None, above=0), density_kg_m3=t.number("density_kg_m3", None, above=0),
        mu=t.number("mu", None, at_least=0), gamma_m=t.number("gamma_m", None, at_least=0),
        fallback=t.string("fallback", None, choices=("convex_hull",)),
        geometry=t.string("geometry", None, choices=("collision", "visual")),
        units=t.string("units", None, choices=tuple(UNITS)),
    )
    if physics["mass_kg"] is not None and physics["density_kg_m3"] is not None:
        raise t.error("density_kg_m3", "give mass_kg or density_kg_m3, not both")
    label = t.string("label", None)
    if t.has("name") == t.has("path"):
        raise t.error(None, "give the object a catalogue name = \"...\" or a path = \"...\" (one of them)")
    if t.has("name"):
        if physics["units"] not in (None, "m"):
            raise t.error("units", "a catalogue object is in metres; units is for a path = \"...\" to mesh files")
        name = t.string("name")
        try:
            catalogue_entry(name)
        except ObjectError as err:
            raise t.error("name", str(err)) from None
        found = [(label or name, name)]
    else:
        pattern = t.string("path")
        files = _files(t, base, pattern)
        if label is not None and len(files) > 1:
            raise t.error("label", f"a label names one object, and path {pattern!r} matches {len(files)} files")
        found = [(label or f.stem, str(f)) for f in files]
    t.finish()
    return [ObjectEntry(name, source, **physics) for name, source in found]


def _files(t: Table, base: Path, pattern: str) -> list[Path]:
    full = (base / Path(pattern).expanduser()).resolve()
    if any(c in pattern for c in GLOB_CHARACTERS):
        files = sorted(Path(p) for p in glob.glob(str(full), recursive=True) if Path(p).is_file())
        if not files:
            raise t.error("path", f"{pattern!r} matches no file (looked in {full.parent})")
    elif not full.is_file():
        raise t.error("path", f"no such file: {full}")
    else:
        files = [full]
    for f in files:
        if f.suffix.lower() not in SUPPORTED_FORMATS:
            raise t.error("path", f"{f.name}: not a supported format ({', '.join(SUPPORTED_FORMATS)})")
    return files


def _generator(t: Table) -> GeneratorEntry:
    name = t.string("name")
    n = t.integer("n", 10, at_least=1)
    label = t.string("label", name)
    settings = t.mapping("settings")
    gripper = t.string("gripper", None)
    if gripper is not None:
        settings["gripper"] = gripper
    instruction = t.string("instruction", None)
    t.finish()
    try:
        make_generator(name, **settings)  # an unknown generator, setting or gripper is refused here
    except PluginError as err:
        raise t.error("name", str(err)) from None
    except ConfigError as err:
        raise t.error(None, str(err)) from None
    return GeneratorEntry(label, name, n, settings, instruction)


def _attack(t: Table) -> AttackEntry:
    recipe = _installed(t, "recipe", "advgrasp", recipe_names(), "recipe")
    search = _installed(t, "search", "annealing", search_names(), "search")
    deformation = _installed(t, "deformation", "lattice", deformation_names(), "deformation")
    if t.has("budgets_m"):
        if t.has("budget_m"):
            raise t.error("budgets_m", "give budget_m or budgets_m, not both")
        budgets = t.numbers("budgets_m", above=0)
    else:
        budgets = (t.number("budget_m", above=0),)
    entry = AttackEntry(
        label=t.string("label", search), budgets_m=budgets, recipe=recipe, search=search,
        iterations=t.integer("iterations", DEFAULTS.iterations, at_least=1),
        volume_bound=t.number("volume_bound", 0.05, above=0, below=1),
        register=t.boolean("register", True), replan=t.boolean("replan", DEFAULTS.replan),
        checkpoint_every=t.integer("checkpoint_every", 100, at_least=1),
        objective=t.table("objective").build(ObjectiveSettings),
        schedule=t.table("schedule").build(AnnealingSchedule),
        deformation=deformation, search_settings=t.mapping("search_settings"),
        deformation_settings=t.mapping("deformation_settings"),
        contacts=t.string("contacts", DEFAULTS.contacts, choices=CONTACT_MODELS),
        physics_stage=t.boolean("physics_stage", DEFAULTS.physics_stage),
        physics=t.table("physics").build(PhysicsStageSettings),
    )
    t.finish()
    return entry


def _installed(t: Table, key: str, default: str, names: list[str], what: str) -> str:
    """A plugin's name under ``key``, one of the installed ``names``."""
    name = t.string(key, default)
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise t.error(key, f"unknown {what} {name!r}; {hint}installed: {', '.join(names)}")
    return name


def _simulation(t: Table) -> Simulation:
    enabled = t.boolean("enabled", DEFAULTS.trials)
    shape = t.string("shape", "moved", choices=ATTACK_SHAPES)
    at_f_max = t.boolean("at_f_max", False)
    trial = t.build(TrialSettings)
    if trial.force_N is None and trial.force_factor is None:  # the attack's trial force (attacks.defaults)
        trial = replace(trial, force_factor=DEFAULTS.trial_force_factor)
    return Simulation(enabled, trial, shape, at_f_max)
