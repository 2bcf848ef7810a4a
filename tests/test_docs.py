"""The docs as a newcomer reads them: a short README free of history, links that resolve, the
pages read off the code equal to it, and one version everywhere."""

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"
#: The README's size limit, bytes.
README_MAX_BYTES = 12_000
#: Words of a lab notebook, not of a front door (matched case-insensitively, whole words).
HISTORY_WORDS = (
    "release",
    "releases",
    "previous",
    "throwaway",
    "slow day",
    "slower day",
    "tried",
    "until now",
    "no longer",
    "commit",
)
LINK = re.compile(r"\]\(([^)\s]+)\)")


def _pages() -> list[Path]:
    """README.md, CHANGELOG.md and every hand-written or generated page under docs/ (the runs'
    own summaries included)."""
    return [REPO / "README.md", REPO / "CHANGELOG.md", *sorted(DOCS.rglob("*.md"))]


def test_the_readme_is_short_and_free_of_history():
    text = (REPO / "README.md").read_text()
    assert len(text.encode()) <= README_MAX_BYTES
    found = [w for w in HISTORY_WORDS if re.search(rf"\b{w}\b", text, re.IGNORECASE)]
    assert not found, found


def test_every_relative_link_resolves():
    broken = []
    for page in _pages():
        for target in LINK.findall(page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue  # a web address or an anchor of the page itself
            if not (page.parent / target.split("#")[0]).exists():
                broken.append((page.relative_to(REPO).as_posix(), target))
    assert not broken


def test_the_lab_notes_are_linked_from_the_index_alone():
    linking = sorted(
        page.relative_to(REPO).as_posix()
        for page in _pages()
        if page.parent != DOCS / "lab" and any("lab/" in t for t in LINK.findall(page.read_text()))
    )
    assert linking == ["docs/index.md"]


def test_the_pages_read_off_the_code_equal_it():
    from pour_gym.commands.docs import PAGES

    stale = [name for name, page in PAGES.items() if (DOCS / name).read_text() != page()]
    assert not stale, f"regenerate with python -m pour_gym.commands.docs: {stale}"


def test_the_readme_results_are_rows_of_the_results_page():
    """The README's headline table is a subset of ``docs/results.md``'s rows (which
    ``tests/test_results.py`` holds to the committed runs)."""
    results = (DOCS / "results.md").read_text().splitlines()
    readme = (REPO / "README.md").read_text().splitlines()
    rows = [r.replace("](docs/results/", "](results/") for r in readme if r.startswith("| [")]
    assert len(rows) >= 3
    assert all(r in results for r in rows), rows


def test_the_index_names_every_module():
    index = (DOCS / "index.md").read_text()
    missing = [
        p.relative_to(REPO).as_posix()
        for folder in ("pour_gym", "agents")
        for p in sorted((REPO / folder).rglob("*.py"))
        if p.stem not in ("__init__", "__main__") and p.name not in index
    ]
    assert not missing


def test_one_version_everywhere():
    import pour_gym

    try:
        import tomllib
    except ImportError:  # Python 3.10: pip's own copy of the same parser
        from pip._vendor import tomli as tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    changelog = (REPO / "CHANGELOG.md").read_text()
    released = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", changelog, re.M)
    assert released, "no released version in CHANGELOG.md"
    assert released[0] == pour_gym.__version__ == project["version"]
    assert project["license"] == "MIT" and "MIT License" in (REPO / "LICENSE").read_text()
    # The env's Version History names package versions.
    from pour_gym.env import PourEnv

    history = PourEnv.__doc__.split("## Version History", 1)[1]
    assert f"pour_gym {released[-1]}" in history and pour_gym.__version__ in history


@pytest.mark.parametrize("page", ["env.md", "commands.md", "results.md", "break_checks.md"])
def test_generated_pages_say_what_writes_them(page):
    head = (DOCS / page).read_text()[:600]
    assert re.search(r"`(python |pour-gym )[^`]+`", head), head


#: What the README and each shipped policy's own README say of it (the rows of their tables).
POLICY_FACTS = ("algorithm", "training tasks", "camera", "recipe and checkpoint chosen on")


def test_every_shipped_policy_says_what_trained_it_and_what_chose_it():
    """For each shipped policy: a README row naming its algorithm, training tasks, camera and
    selection set, and the same four rows (with the test set) in its own README; a policy
    named after PPO had PPO's updates (its zip's count, said in both READMEs), one that had
    none is named after its method and says so."""
    from stable_baselines3 import PPO

    from agents.loader import SHIPPED

    readme = (REPO / "README.md").read_text().splitlines()
    head = next(line for line in readme if line.startswith("| policy | algorithm |"))
    assert [c.strip() for c in head.strip("|").split("|")][1:] == list(POLICY_FACTS)
    for name, zip_path in SHIPPED.items():
        row = next((line for line in readme if line.startswith(f"| `{name}` |")), None)
        assert row is not None, f"README.md has no row for {name}"
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        assert len(cells) == 5 and all(cells), row
        own = (zip_path.parent / "README.md").read_text()
        for fact in (*POLICY_FACTS, "test set"):
            assert re.search(rf"^\| {fact} \| \S", own, re.M), (name, fact)
        algorithm = re.search(r"^\| algorithm \| (.*)$", own, re.M).group(1)
        assert "PPO" in algorithm, (name, algorithm)
        if name in ("ppo", "dagger"):  # their zips count the updates (kept through export)
            n_updates = PPO.load(zip_path, device="cpu")._n_updates
            assert (n_updates > 0) == (name == "ppo"), (name, n_updates)
            said = f"{n_updates:,} PPO updates" if n_updates else "0 PPO updates"
            assert said in algorithm and said in cells[1], (name, said, algorithm, cells[1])


def _minutes(seconds: float) -> str:
    return f"{int(seconds // 60)}:{int(round(seconds % 60)):02d}"


def test_the_readmes_suite_time_is_the_committed_durations_file():
    """``docs/test_durations.txt`` is the default suite's own output (``--durations=25``) with
    the command's wall time: that is the README's figure, within the 6-minute budget."""
    text = (DOCS / "test_durations.txt").read_text()
    assert 'pytest -m "not slow and not heavy" -n auto --durations=25' in text
    assert "slowest 25 durations" in text
    closing = re.findall(r"^=+ .*\b(\d+) passed.* in ([\d.]+)s", text, re.M)
    assert closing, "no closing line of pytest"
    seconds = float(re.search(r"Wall time of the whole command .*?: (\d+) s", text, re.S).group(1))
    assert seconds >= float(closing[-1][1])
    assert seconds <= 6 * 60, seconds
    readme = (REPO / "README.md").read_text()
    assert f"({_minutes(seconds)} on 2 cores, `docs/test_durations.txt`)" in readme


def test_the_readmes_main_job_time_is_its_runs_own():
    """The README's time of the grid rerun is the committed run's wall time (its summary)."""
    summary = (DOCS / "results" / "flow_p-controller" / "summary.md").read_text()
    wall = re.search(r"wall time ([\d.]+) min", summary).group(1)
    assert f"({wall} min on 2 cores, the committed" in (REPO / "README.md").read_text()


def _trial_row(seed_dir: Path) -> str:
    """A trial's row as its README gives it, computed from the seed folder's files."""
    import csv

    with open(seed_dir / "progress.csv", newline="") as fh:
        last = list(csv.DictReader(fh))[-1]
    with open(seed_dir / "test_flow" / "pours.csv", newline="") as fh:
        pours = list(csv.DictReader(fh))
    n = len(pours)
    err = sum(float(p["abs_error_mm"]) for p in pours) / n
    succ = 100.0 * sum(p["success"] == "True" for p in pours) / n
    spill = sum(float(p["spill_ml"]) for p in pours) / n
    time_s = sum(float(p["duration_s"]) for p in pours) / n
    timeouts = sum(p["terminated"] != "True" for p in pours)
    trial, seed = seed_dir.parent.name, seed_dir.name.removeprefix("seed_")
    return (
        f"| {trial} | {seed} | {int(last['timesteps'])} | {float(last['wall_s']) / 60:.1f} | "
        f"{float(last['eval_mean_abs_error_mm']):.2f} | {err:.2f} | {succ:.1f} % | "
        f"{spill:.2f} | {time_s:.1f} | {timeouts} |"
    )


def test_the_trials_page_rows_are_their_runs_own():
    """Each seed's row in docs/lab/results/ppo_trials/README.md is what its files say."""
    folder = DOCS / "lab" / "results" / "ppo_trials"
    page = (folder / "README.md").read_text()
    seeds = sorted(folder.glob("*/seed_*"))
    assert seeds
    for seed_dir in seeds:
        assert _trial_row(seed_dir) in page, seed_dir
