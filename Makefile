# Lint, format, type-check and test, as Stable-Baselines3's Makefile has them.
LINT_PATHS = sb3_skewfit/ tests/ benchmarks/ tools/

.PHONY: lint format check-codestyle type test commit-checks

lint:
	# stop the build on syntax errors and undefined names, then the full rule set
	ruff check ${LINT_PATHS} --select=E9,F63,F7,F82 --output-format=full
	ruff check ${LINT_PATHS}
	python tools/import_graph.py

format:
	ruff check ${LINT_PATHS} --select I --fix
	black ${LINT_PATHS}

check-codestyle:
	black --check ${LINT_PATHS}

type:
	mypy sb3_skewfit

test:
	MUJOCO_GL=egl python -m pytest tests -q

commit-checks: format type lint
