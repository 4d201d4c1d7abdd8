"""
What the study runs: its runs, their ROS domains and gains, and which a resume still has to run.

Run labels are ``<scenario>_<gain set>_<law>`` plus a robustness suffix; gain set ``table3`` is
the paper's Table 3 (``exo_control/config/controllers.yaml``) for every law, ``tuned`` the
law's tuned gains of the scenario, ``rehab-tuned`` the law's tuned gains of ``rehab`` (the
device scenarios without retuning); robustness runs keep their group's gains (no retuning).
Table 3 is planned for the scenarios without a device only, ``rehab-tuned`` for those with
one (:func:`applies`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import hashlib
import json
import os
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from exo_bringup.main_job import recorded_topics
from exo_graph.contract import JOINT_STATES_TOPIC

__all__ = ['StudyError', 'RunSpec', 'applies', 'plan_runs', 'robustness_group', 'assign_domains',
           'default_domain_base', 'parse_controllers', 'parse_scenarios', 'parse_gain_sets',
           'gains_file', 'bag_gaps']

DEFAULT_CONTROLLERS = ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')
DEFAULT_SCENARIOS = ('rehab', 'rehab_device', 'rehab_spastic', 'paper')
#: Gain sets: each law's tuned gains of the scenario, rehab's tuned gains, or Table 3.
GAIN_SETS = ('tuned', 'rehab-tuned', 'table3')
DEFAULT_GAIN_SETS = ('tuned', 'rehab-tuned', 'table3')
GAIN_SET_TEXT = {
    'table3': "the paper's Table 3 (`exo_control/config/controllers.yaml`) for every law "
              '(planned on the scenarios without a device)',
    'tuned': "each law's tuned gains for the scenario "
             '(`exo_control/config/tuned/<scenario>/<law>.yaml`, from `ros2 run exo_control '
             'tune`)',
    'rehab-tuned': "each law's tuned gains of `rehab` (`exo_control/config/tuned/rehab/"
                   '<law>.yaml`) on a device scenario: robustness without retuning',
}
NOMINAL_MASS = 75.0
#: (run-name suffix, wearer's mass kg): -30 % and +30 % of the nominal 75 kg.
MASS_VARIANTS = (('mass-30', 52.5), ('mass+30', 97.5))
#: Sensor noise of the robustness runs: std of q (rad), std of qdot (rad/s).
NOISE_STD = (1e-3, 1e-2)
DEFAULT_NOISE_SEEDS = 5
#: ROS domains of the runs: DOMAIN_MIN..DOMAIN_MAX (Fast DDS's valid range with default ports).
DOMAIN_MIN, DOMAIN_MAX = 0, 232
DOMAIN_SPAN = DOMAIN_MAX - DOMAIN_MIN + 1
RUN_FILE = 'run.json'
#: What a run folder holds (an unfinished one is removed and run again with --resume).
RUN_ENTRIES = frozenset({'bag', 'launch.log', RUN_FILE})


class StudyError(Exception):
    """A usage error; the message is one line (exit code 2)."""


@dataclass(frozen=True)
class RunSpec:
    """
    One run of the study.

    Attributes
    ----------
    label : str
        Run name (folder, report label): ``<scenario>_<gain set>_<law>``, plus ``_mass-30``,
        ``_mass+30`` or ``_noise_s<seed>`` for a robustness run.
    controller : str
    scenario : str
    gain_set : str
        ``tuned`` or ``table3``.
    variant : str
        ``nominal``, ``mass-30``, ``mass+30`` or ``noise``.
    body_mass : float
        Wearer's mass, kg.
    noise_q_std, noise_qdot_std : float
        Sensor noise on the published q (rad) and qdot (rad/s).
    noise_seed : int

    """

    label: str
    controller: str
    scenario: str = 'rehab'
    gain_set: str = 'table3'
    variant: str = 'nominal'
    body_mass: float = NOMINAL_MASS
    noise_q_std: float = 0.0
    noise_qdot_std: float = 0.0
    noise_seed: int = 0

    @property
    def group(self) -> Tuple[str, str]:
        """(scenario, gain set)."""
        return self.scenario, self.gain_set

    @property
    def nominal_label(self) -> str:
        """Label of the nominal run of the same scenario, gain set and law."""
        return f'{self.scenario}_{self.gain_set}_{self.controller}'

    def launch_args(self) -> List[str]:
        """Return the launch arguments beyond the controller, scenario, gains and duration."""
        return [f'body_mass:={self.body_mass}', f'noise_q_std:={self.noise_q_std}',
                f'noise_qdot_std:={self.noise_qdot_std}', f'noise_seed:={self.noise_seed}']

    def describe(self) -> str:
        """Short human description (law, scenario, gains, wearer, noise)."""
        noise = (f'noise {self.noise_q_std:g} rad / {self.noise_qdot_std:g} rad/s seed '
                 f'{self.noise_seed}' if self.noise_q_std or self.noise_qdot_std else 'no noise')
        return (f'{self.controller}, scenario {self.scenario}, {self.gain_set} gains, wearer '
                f'{self.body_mass:g} kg, {noise}')


def _names(text: str, option: str, example: Sequence[str]) -> Tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(','))
    if not text.strip() or any(not n for n in names):
        raise StudyError(f'{option} {text!r}: expected comma-separated names, e.g. '
                         f'{",".join(example)}')
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise StudyError(f'{option}: {dup[0]!r} given twice')
    return names


def parse_controllers(text: str) -> Tuple[str, ...]:
    """``a,b,c`` -> names, each a registered controller, no duplicates."""
    from exo_control.laws import controller_names
    names = _names(text, '--controllers', DEFAULT_CONTROLLERS)
    known = controller_names()
    unknown = [n for n in names if n not in known]
    if unknown:
        raise StudyError(f'--controllers: unknown controller {unknown[0]!r}; choose from '
                         f'{", ".join(known)}')
    return names


def parse_scenarios(text: str) -> Tuple[str, ...]:
    """``rehab,paper`` -> names, each loadable by ``load_scenario``, no duplicates."""
    from exo_description.scenario import ScenarioError, load_scenario
    names = _names(text, '--scenarios', DEFAULT_SCENARIOS)
    for n in names:
        try:
            scenario = load_scenario(n)
        except ScenarioError as exc:
            raise StudyError(f'--scenarios: {exc}') from None
        if scenario.name != n:  # a path: the labels and the launch need the installed name
            raise StudyError(f'--scenarios: {n!r}: give an installed scenario by name')
    return names


def parse_gain_sets(text: str) -> Tuple[str, ...]:
    """``tuned,table3`` -> gain set names (:data:`GAIN_SETS`), no duplicates."""
    names = _names(text, '--gain-sets', DEFAULT_GAIN_SETS)
    unknown = [n for n in names if n not in GAIN_SETS]
    if unknown:
        raise StudyError(f'--gain-sets: unknown gain set {unknown[0]!r}; choose from '
                         f'{", ".join(GAIN_SETS)}')
    return names


def robustness_group(scenarios: Sequence[str], gain_sets: Sequence[str]) -> Tuple[str, str]:
    """
    Return (scenario, gain set) of the robustness runs.

    The first scenario, tuned gains if ``tuned`` is among the gain sets, else the first gain set.
    """
    return scenarios[0], ('tuned' if 'tuned' in gain_sets else gain_sets[0])


def applies(scenario: str, gain_set: str) -> bool:
    """
    Whether the study runs ``gain_set`` on ``scenario``.

    ``table3`` on the scenarios without a device (Table 3 was written for the paper's plant;
    on rehab's drives MFC with it is already unstable); ``rehab-tuned`` on those with one (the
    device without retuning); ``tuned`` everywhere.
    """
    if gain_set == 'tuned':
        return True
    from exo_description.scenario import load_scenario
    device = load_scenario(scenario).device_path is not None
    return device if gain_set == 'rehab-tuned' else not device


def plan_runs(controllers: Sequence[str], robustness: bool, *,
              scenarios: Sequence[str] = DEFAULT_SCENARIOS,
              gain_sets: Sequence[str] = DEFAULT_GAIN_SETS,
              noise_seeds: int = DEFAULT_NOISE_SEEDS) -> List[RunSpec]:
    """
    Return the study's runs, in order.

    The nominal runs (scenario, then gain set, then law), then the robustness runs (law by law:
    mass -30 %, mass +30 %, noise seeds 1..``noise_seeds``) of :func:`robustness_group`.
    """
    if noise_seeds < 1:
        raise StudyError(f'--noise-seeds {noise_seeds}: expected >= 1')
    runs = [RunSpec(label=f'{s}_{g}_{c}', controller=c, scenario=s, gain_set=g)
            for s in scenarios for g in gain_sets if applies(s, g) for c in controllers]
    if robustness:
        s, g = robustness_group(scenarios, gain_sets)
        for c in controllers:
            base = f'{s}_{g}_{c}'
            for suffix, mass in MASS_VARIANTS:
                runs.append(RunSpec(label=f'{base}_{suffix}', controller=c, scenario=s,
                                    gain_set=g, variant=suffix, body_mass=mass))
            for seed in range(1, noise_seeds + 1):
                runs.append(RunSpec(label=f'{base}_noise_s{seed}', controller=c, scenario=s,
                                    gain_set=g, variant='noise', noise_q_std=NOISE_STD[0],
                                    noise_qdot_std=NOISE_STD[1], noise_seed=seed))
    return runs


def default_domain_base(env: Optional[Mapping[str, str]] = None) -> int:
    """
    Return the first run's ROS domain unless ``--domain-base`` says.

    The environment's ``ROS_DOMAIN_ID`` + 1 (wrapped into 0..232), 1 when it is unset: a
    test's domain and the shell's own graph are never used by the study's runs.
    """
    env = os.environ if env is None else env
    text = env.get('ROS_DOMAIN_ID', '').strip()
    if not text:
        return DOMAIN_MIN + 1
    try:
        value = int(text)
    except ValueError:
        raise StudyError(f'ROS_DOMAIN_ID={text!r} is not an integer (set --domain-base or fix '
                         f'the environment)') from None
    return DOMAIN_MIN + (value + 1 - DOMAIN_MIN) % DOMAIN_SPAN


def assign_domains(n: int, base: int) -> List[int]:
    """
    Return the ROS domain of each of ``n`` runs.

    ``base``, ``base + 1``, ... wrapping inside :data:`DOMAIN_MIN`..:data:`DOMAIN_MAX`; all
    distinct.

    Raises
    ------
    StudyError
        If ``base`` is outside the range or there are more runs than domains.

    """
    if not DOMAIN_MIN <= base <= DOMAIN_MAX:
        raise StudyError(f'--domain-base {base}: expected {DOMAIN_MIN}..{DOMAIN_MAX}')
    if n > DOMAIN_SPAN:
        raise StudyError(f'{n} runs need {n} ROS domains, only {DOMAIN_SPAN} exist '
                         f'({DOMAIN_MIN}..{DOMAIN_MAX}); run fewer at once')
    return [DOMAIN_MIN + (base - DOMAIN_MIN + k) % DOMAIN_SPAN for k in range(n)]


def gains_file(scenario: str, gain_set: str, law: str) -> Path:
    """Return the gains file of a run (it may not exist for ``tuned``)."""
    from exo_description.scenario import table3_gains_path, tuned_gains_path
    if gain_set == 'table3':
        return table3_gains_path()
    return tuned_gains_path('rehab' if gain_set == 'rehab-tuned' else scenario, law)


def _check_gains(specs: Sequence[RunSpec]) -> Dict[Tuple[str, str, str], Path]:
    """Every run's gains file, checked to exist and to load (else a usage error)."""
    from exo_control.gains import GainsError, load_gains
    out: Dict[Tuple[str, str, str], Path] = {}
    for spec in specs:
        key = (spec.scenario, spec.gain_set, spec.controller)
        if key in out:
            continue
        path = gains_file(*key)
        if not path.is_file():
            raise StudyError(
                f'--gain-sets tuned: no tuned gains of {spec.controller} for scenario '
                f'{spec.scenario} ({path} is missing); produce them with `ros2 run exo_control '
                f'tune --controller {spec.controller} --scenario {spec.scenario} --trials N '
                f'--seed K --out DIR`, copy DIR/best.yaml to ros2_ws/src/exo_control/config/'
                f'tuned/{spec.scenario}/{spec.controller}.yaml and rebuild the workspace, or '
                f'leave tuned out of --gain-sets')
        try:
            load_gains(path)
        except GainsError as exc:
            raise StudyError(f'gains of {spec.label}: {exc}') from None
        out[key] = path
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ----------------------------------------------------------------------------------------------
# Resume: which runs are finished with these settings
# ----------------------------------------------------------------------------------------------

def bag_gaps(bag: Path, steps: int) -> List[str]:
    """
    List the topics missing messages in the bag's ``metadata.yaml``.

    Topics of :func:`recorded_topics` (and ``/joint_states``) with fewer than one message per step,
    as ``topic (count)``; empty when complete.
    """
    import yaml
    with open(bag / 'metadata.yaml', encoding='utf-8') as stream:
        info = yaml.safe_load(stream)['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: int(t['message_count'])
              for t in info.get('topics_with_message_count', [])}
    per_step = [t for t in recorded_topics() if t.endswith(('controller_state',
                                                            'effort_command'))]
    return [f'{t} ({counts.get(t, 0)})' for t in [JOINT_STATES_TOPIC] + per_step
            if counts.get(t, 0) < steps]


_SETTING_KEYS = ('spec', 'duration', 'intention_at', 'switch_at', 'gains_sha256')


def _settings_of(record: Mapping) -> dict:
    return {k: record.get(k) for k in _SETTING_KEYS}


def _wanted(spec: RunSpec, ns) -> dict:
    key = (spec.scenario, spec.gain_set, spec.controller)
    return {'spec': asdict(spec), 'duration': ns.duration, 'intention_at': ns.intention_at,
            'switch_at': ns.switch_at if ns.intention_at is None else None,
            'gains_sha256': ns.gains_sha[key], 'gains_file': os.fspath(ns.gains[key])}


def _finished(run_dir: Path, spec: RunSpec, ns) -> Optional[dict]:
    """Return the run record of a finished run with these settings; None if not finished."""
    path = run_dir / RUN_FILE
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    want = _settings_of(_wanted(spec, ns))
    if _settings_of(record) != want:
        differ = [k for k in _SETTING_KEYS if record.get(k) != want[k]]
        raise StudyError(f'--resume: {run_dir} holds a run with other settings ({differ[0]}: '
                         f'{json.dumps(record.get(differ[0]))}); use another --out')
    if not (run_dir / 'bag' / 'metadata.yaml').is_file() or \
            bag_gaps(run_dir / 'bag', int(round(ns.duration * 1000))):
        return None
    return record


def _split_finished(ns) -> Tuple[Dict[str, dict], List[RunSpec]]:
    """
    Return (run records of the finished runs by label, runs still to do) of ``ns.specs``.

    With ``--resume`` a run is finished when ``DIR/<run>/run.json`` has the same settings and
    gains file contents and its bag is complete; without it every run is to do. A run folder
    holding anything but what a run writes (:data:`RUN_ENTRIES`) is a usage error.
    """
    records: Dict[str, dict] = {}
    todo = []
    for spec in ns.specs:
        record = _finished(ns.out / spec.label, spec, ns) if ns.resume else None
        if record is not None:
            records[spec.label] = record
            continue
        run_dir = ns.out / spec.label
        foreign = sorted(set(os.listdir(run_dir)) - RUN_ENTRIES) if run_dir.is_dir() else []
        if foreign or (run_dir.exists() and not run_dir.is_dir()):
            raise StudyError(f'--out {ns.out}: {run_dir} is not an unfinished run of the study'
                             f'{f" (holds {foreign[0]})" if foreign else ""}; move it away')
        todo.append(spec)
    return records, todo
