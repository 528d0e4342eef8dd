"""What fanning grading out over a Slurm job array costs, on the same cores.

    python benchmarks/bench_slurm.py [--students 200] [--db URL]

A synthetic class of the bandits assignment (the mix of ``bench_grading.py``) is graded twice
on one PostgreSQL gradebook each: by ``rl-course-grade grade`` with 2 workers, and as a job array
of 2 tasks of 1 core each on the local Slurm cluster (``tools/start_slurm.sh``). It prints both
wall times, the fan-out's own cost per submission (the difference, per submission), and the
time that 300 chapter-5 submissions would take on 10 nodes of 2 cores, from the seconds one
chapter-5 submission costs here (``--seconds-per-ch05``, measured by the pipeline tests).
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

import nbformat  # noqa: E402
from sqlalchemy import create_engine, text  # noqa: E402
from sqlalchemy.engine import make_url  # noqa: E402

from benchmarks.bench_grading import NAME, new_course, synthetic_class  # noqa: E402

URL = os.environ.get("RL_COURSE_TEST_POSTGRES",
                     "postgresql+psycopg://rlcourse:rlcourse@127.0.0.1:5432/postgres")


def _database(url: str) -> str:
    """A new database on the server of ``url``; its URL."""
    name = f"rl_course_bench_{uuid.uuid4().hex[:8]}"
    engine = create_engine(url, isolation_level="AUTOCOMMIT")
    with engine.connect() as connection:
        connection.execute(text(f'create database "{name}"'))
    engine.dispose()
    return make_url(url).set(database=name).render_as_string(hide_password=False)


def _course(root: Path, url: str) -> Path:
    subprocess.run([sys.executable, "-m", "autograder", "setup", str(root), "--db", _database(url)],
                   check=True, stdout=subprocess.DEVNULL)
    subprocess.run([sys.executable, "-m", "autograder", "release", str(root), NAME],
                   check=True, stdout=subprocess.DEVNULL)
    return root


def _wait(job: str) -> None:
    while subprocess.run(["squeue", "-h", "-j", job], capture_output=True, text=True).stdout.strip():
        time.sleep(0.5)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--students", type=int, default=200)
    parser.add_argument("--db", default=URL, help="a PostgreSQL server URL (a database is made on it)")
    parser.add_argument("--seconds-per-ch05", type=float, default=45.0,
                        help="CPU seconds one chapter-5 submission costs to grade")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        first = new_course(scratch / "release-only")
        release = nbformat.read(first / "release" / NAME / f"{NAME}.ipynb", as_version=4)
        folder = scratch / "export"
        folder.mkdir()
        for student, notebook in synthetic_class(release, args.students).items():
            path = folder / f"{student}.ipynb"
            path.write_bytes(notebook) if isinstance(notebook, bytes) else nbformat.write(notebook, path)
        one = _course(scratch / "one-machine", args.db)
        start = time.monotonic()
        subprocess.run([sys.executable, "-m", "autograder", "grade", str(one), NAME, str(folder),
                        "--workers", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        single = time.monotonic() - start
        array = _course(scratch / "array", args.db)
        subprocess.run([sys.executable, "-m", "autograder", "slurm", str(array), NAME, str(folder),
                        "--tasks", "2", "--cpus-per-task", "1"], check=True, stdout=subprocess.DEVNULL)
        start = time.monotonic()
        job = subprocess.run(["sbatch", "--parsable", str(array / ".grading" / "slurm" / f"{NAME}.sh")],
                             capture_output=True, text=True, check=True).stdout.strip()
        _wait(job)
        fanned = time.monotonic() - start
    count = args.students
    print(f"{count} submissions of {NAME} on {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    print(f"one machine, 2 workers:         {single:8.1f} s  ({single / count:.2f} s/submission)")
    print(f"job array, 2 tasks x 1 core:    {fanned:8.1f} s  ({fanned / count:.2f} s/submission)")
    print(f"fan-out's own cost:             {(fanned - single) / count:8.2f} s/submission (target <= 0.2)")
    hours = 300 * args.seconds_per_ch05 / (10 * 2) / 3600
    print(f"300 chapter-5 submissions at {args.seconds_per_ch05:g} s each on 10 nodes x 2 cores: "
          f"{hours * 60:.0f} min (plus the fan-out's cost)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
