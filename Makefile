# Knee flexion/extension with IMUs: a reproduction of McGrath, Fineman & Stirling (2018).
#
# This Makefile is the DAG of the compendium: every output depends on exactly what it is
# made from (notebook source, parameters files, analysis/ sources, data). `make help`.

SHELL := bash
.SHELLFLAGS := -euo pipefail -c
.DELETE_ON_ERROR:
.SECONDARY:
.SUFFIXES:
MAKEFLAGS += --no-builtin-rules --warn-undefined-variables

# ---------------------------------------------------------------- configuration
# Every variable a user may set; `make help` lists them with their defaults from the `#:` lines.
#: STUDY         a folder of your own study: STUDY/data-manifest.csv, STUDY/params/<ID>.yaml; build, figures, tables, rendered go there too. Or a BIDS-Motion dataset (docs/bids.md): its manifest and params are generated into STUDY/derivatives/knee-pca, where everything else goes
STUDY     ?=
# A BIDS root (dataset_description.json): the study folder is its derivatives/knee-pca.
BIDS_ROOT := $(if $(STUDY),$(if $(wildcard $(STUDY)/dataset_description.json),$(STUDY)))
STUDY_DIR := $(if $(BIDS_ROOT),$(STUDY)/derivatives/knee-pca,$(STUDY))
#: BIDS_TASK     the task of a BIDS study whose runs are the trials
BIDS_TASK ?= TUG
#: BIDS_STATIC_TASK the task of a BIDS study's static trial (empty: none)
BIDS_STATIC_TASK ?= static
#: MANIFEST      the data manifest (the only way the pipeline finds its inputs)
MANIFEST  ?= $(if $(STUDY),$(STUDY_DIR)/data-manifest.csv,data-manifest.csv)
#: PARAMS        folder of the per-subject parameters files <ID>.yaml (docs/parameters.md)
PARAMS    ?= $(if $(STUDY),$(STUDY_DIR)/params,params/subjects)
#: BUILD         where everything generated goes (cohort, results, executed notebooks + index.html)
BUILD     ?= $(if $(STUDY),$(STUDY_DIR)/build,build)
#: FIGURES       where the figures are written (the compendium's are published in figures/)
FIGURES   ?= $(if $(STUDY),$(STUDY_DIR)/figures,figures)
#: TABLES        where the tables are written (the compendium's are published in tables/)
TABLES    ?= $(if $(STUDY),$(STUDY_DIR)/tables,tables)
#: RENDERED      where the published rendered notebooks go (pooled stages + Figure 2's subject)
RENDERED  ?= $(if $(STUDY),$(STUDY_DIR)/rendered,rendered)
#: SUBJECT       the subject of make subject, e.g. make subject SUBJECT=Y2
SUBJECT   ?=
#: TRIALS        only these trials for every subject, e.g. TRIALS="6 7" (default: each file's trials)
TRIALS    ?=
#: TRUTH         truth of the pooled tables and figures: opensim (the paper's) or generator (synthetic data only)
TRUTH     ?= opensim
#: JOBS          jobs make all runs at once
JOBS      ?= 2
#: V             V=1 echoes every command and streams every job's output
V         ?=
#: FIG2_SUBJECT  subject of Figure 2 (empty: the analysed trial nearest the median simIMU RMSE0)
FIG2_SUBJECT  ?=
#: FIG2_TRIAL    trial of Figure 2 (with FIG2_SUBJECT)
FIG2_TRIAL    ?=
#: FIG4_SUBJECT  subject of Figure 4, the paper's; the Figure 2 rule when the study lacks it
FIG4_SUBJECT  ?= Y1
#: FIG4_TRIAL    trial of Figure 4
FIG4_TRIAL    ?= 6
#: FIG5_SUBJECTS subjects of Figure 5b-c, the paper's; absent ones replaced by those nearest the median
FIG5_SUBJECTS ?= Y2 Y4
#: PYTHON        the CPython 3.11 that creates .venv
PYTHON    ?= python3
#: VENV          the virtual environment
VENV      ?= .venv
#: COHORT_ARGS   extra arguments of the cohort generator, e.g. "--subjects Y1,Y2 --trials 6,7"
COHORT_ARGS ?=
#: BENCH_ARGS    make bench BENCH_ARGS=--full also times a cold make all
BENCH_ARGS ?=
#: FACTORIAL_DESIGN the design of params/factorial.yaml that make factorial runs (default, full, tiny)
FACTORIAL_DESIGN ?= default
#: DASK_SCHEDULER an existing Dask scheduler for make factorial (tcp://host:8786); empty: a LocalCluster of JOBS workers
DASK_SCHEDULER ?=
#: BLAS_CORETYPE the OpenBLAS kernel of every job on x86-64 (README, Checking the published outputs); empty: the CPU's own
BLAS_CORETYPE ?= $(if $(filter x86_64 amd64,$(shell uname -m)),Prescott)
PY        := $(VENV)/bin/python
HELP_VARS := STUDY BIDS_TASK BIDS_STATIC_TASK MANIFEST PARAMS BUILD FIGURES TABLES RENDERED SUBJECT TRIALS TRUTH JOBS V \
             FIG2_SUBJECT FIG2_TRIAL FIG4_SUBJECT FIG4_TRIAL FIG5_SUBJECTS PYTHON VENV COHORT_ARGS BENCH_ARGS \
             FACTORIAL_DESIGN DASK_SCHEDULER BLAS_CORETYPE
# Quiet by default: every job prints one line when it finishes (analysis/progress.py).
ifeq ($(V),)
.SILENT:
endif

# Subjects in natural order (Y2 before Y10), from the parameters files via $(TRIALS_MK).
SUBJECTS  ?= $(or $(SUBJECTS_NATURAL),$(sort $(basename $(notdir $(wildcard $(PARAMS)/*.yaml)))))
# Two-digit trial numbers per subject, from the parameters files (or TRIALS when set).
pad        = $(foreach t,$(1),$(if $(filter 1 2 3 4 5 6 7 8 9,$(t)),0$(t),$(t)))
trials_of  = $(if $(strip $(TRIALS)),$(call pad,$(TRIALS)),$(TRIALS_$(1)))
VENV_STAMP := $(VENV)/.requirements-installed
KERNEL     := $(VENV)/share/jupyter/kernels/python3/kernel.json

export PYTHONHASHSEED := 0
# one BLAS/OpenMP thread per process, in every rule (also OpenSim's own OpenBLAS, and MKL
# where numpy uses it): deterministic reductions, and make runs jobs in parallel. One OpenBLAS
# kernel too, whatever the CPU or the caller's environment: NumPy's BLAS composes matplotlib's
# transforms, and the CPU's FMA kernel moved an antialiased edge of figures/methods.png (README,
# Checking the published outputs). Prescott is the kernel analysis/opensim/runtime.py gives
# OpenSim's own OpenBLAS (OPENSIM_BLAS_CORETYPE; tests/test_make_ux.py checks they agree).
export OPENBLAS_NUM_THREADS := 1
export OMP_NUM_THREADS := 1
export MKL_NUM_THREADS := 1
ifneq ($(BLAS_CORETYPE),)
export OPENBLAS_CORETYPE := $(BLAS_CORETYPE)
endif
export MPLBACKEND := Agg
export SOURCE_DATE_EPOCH := 0
export JUPYTER_PATH := $(abspath $(VENV))/share/jupyter
export JUPYTER_PLATFORM_DIRS := 1
export PYDEVD_DISABLE_FILE_VALIDATION := 1
export OPENSIM_LOG_DIR := $(abspath $(BUILD))/log

# Which analysis/ files a rule runs is generated from the import graph (analysis/deps.py) into
# $(DEPS_MK): PYDEPS_<module> for `python -m <module>`, NBDEPS_<stem> for a notebook and its
# runner. Editing a module reruns exactly the rules that import it. Data files that modules
# read (params/*.yaml, data/paper/*.csv) are listed by the rules themselves. What would an
# edit rerun? `make -q -o build/make/deps.mk -W analysis/opensim/ik.py <target>; echo $?` (1: remade);
# tests/test_make.py checks the whole DAG (make -n hides grouped targets' other files).
ANALYSIS_PY := $(shell find analysis -name '*.py' -not -path '*/__pycache__/*' | LC_ALL=C sort)
NOTEBOOKS   := $(sort $(wildcard notebooks/*.ipynb))
RUN_MODULES := analysis.cohort analysis.cohort.bids_export analysis.io.bids_study analysis.opensim.stage_scale analysis.opensim.stage_ik analysis.params analysis.report.index \
               analysis.report.publish \
               analysis.factorial
OSIM_PARAMS := params/opensim.yaml
RUN_NB      = $(PY) -m analysis.notebook
# $(call job,<label>,<output shown>) before a command that is not a notebook: it prints the job's
# one progress line (notebooks print their own); V=1 streams the command's output instead.
job         = $(PY) -m analysis.progress run --label "$(1)" --show "$(2)" $(if $(V),--stream) --
job_stream  = $(PY) -m analysis.progress run --label "$(1)" --show "$(2)" --stream --
PROGRESS    = $(PY) -m analysis.progress
PROGRESS_FILE = $(abspath $(BUILD))/make/progress.tsv
# count of the jobs a make would run, for the k/N of the progress lines
count_jobs  = $$($(MAKE) -n --no-print-directory $(1) 2>/dev/null | grep -c -e '-m analysis.notebook ' -e '-m analysis.progress run ' || true)
NB          = $(BUILD)/nb
RES         = $(BUILD)/results
empty      :=
space      := $(empty) $(empty)
comma      := ,
TRIALS_ARG  = $(if $(strip $(TRIALS)),-p trials "[$(subst $(space),$(comma),$(strip $(TRIALS)))]")
COMMON_P    = -p manifest $(MANIFEST) -p build_dir $(BUILD)

# The embedded synthetic cohort is generated (GENERATE=1, the default for the default
# manifest); a user's own manifest (MANIFEST=path) is used as it is.
GENERATE   ?= $(if $(filter data-manifest.csv,$(MANIFEST)),1,)
DATA_STAMP := $(BUILD)/data/synthetic/.generated
DATA       := $(if $(GENERATE),$(DATA_STAMP),$(MANIFEST))
list        = [$(subst $(space),$(comma),$(strip $(1)))]

# Per-subject trial lists (from the parameters files) and module dependencies (from the
# import graph), generated; make remakes and rereads them before anything else.
TRIALS_MK := $(BUILD)/make/trials.mk
DEPS_MK   := $(BUILD)/make/deps.mk
DEPS_SOURCES :=
ifneq ($(filter-out help clean distclean venv lint,$(or $(MAKECMDGOALS),help)),)
  include $(TRIALS_MK) $(DEPS_MK)
endif

.PHONY: all help venv data data-bids ingest opensim subjects subject pooled methods factorial test lint check bench clean distclean _all FORCE docs

help: ## list the targets and the variables a user may set, with their defaults
	@echo "targets:"
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | sort | column -t -s $$'\t' | sed 's/^/  /'
	@echo; echo "variables (make <target> NAME=value; [default]):"
	@$(foreach v,$(HELP_VARS),printf '  %-14s %s [%s]\n' '$(v)' "$$(sed -n 's/^#: $(v)  *//p' Makefile)" '$(strip $($(v)))';)

# ---------------------------------------------------------------- environment
venv: $(VENV_STAMP) $(KERNEL) ## create .venv from requirements.txt (done automatically)

# The pins of requirements.txt are resolved for CPython 3.11 (runtime.txt): say so in one line
# before pip would fail on another version.
PY_NEED := 3.11
py_version = $$($(1) -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || echo "not found")
need_python = v=$(call py_version,$(1)); test "$$v" = "$(PY_NEED)" || { echo "error: $(1): Python $$v, but this compendium needs CPython $(PY_NEED) (requirements.txt pins, runtime.txt); install it and run make PYTHON=python$(PY_NEED)$(2)" >&2; exit 2; }
# The exact pins first, then the project itself, editable and without its dependencies (they
# are the pins), built by the pinned setuptools (no download): .venv/bin/angle, and `analysis`
# importable from any folder (a Dask scheduler or worker started elsewhere, README).
$(VENV_STAMP): requirements.txt pyproject.toml
	if test -x $(PY); then $(call need_python,$(PY), after removing $(VENV) (make distclean)); \
	else $(call need_python,$(PYTHON),) && $(PYTHON) -m venv $(VENV); fi
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $@

$(KERNEL): $(VENV_STAMP)
	$(PY) -m ipykernel install --prefix $(abspath $(VENV)) --name python3 \
	  --display-name "Python 3 (knee-pca .venv)" > /dev/null
	touch $@

$(TRIALS_MK): $(wildcard $(PARAMS)/*.yaml) $(if $(BIDS_ROOT),$(MANIFEST)) $(PYDEPS_analysis.params) | $(VENV_STAMP)
	mkdir -p $(@D)
	$(PY) -m analysis.params makefile $(if $(BIDS_ROOT),$$(find $(PARAMS) -maxdepth 1 -name '*.yaml' | LC_ALL=C sort),$(wildcard $(PARAMS)/*.yaml)) > $@.tmp
	mv $@.tmp $@

# A BIDS study (STUDY=<BIDS root>): its manifest, subjects.csv and params/<ID>.yaml, generated
# from participants.tsv and the recordings' entities (analysis/io/bids_study.py, docs/bids.md);
# remade when a .tsv or .json of the dataset changes. trials.mk depends on it, so make rereads
# the subjects before anything else.
ifneq ($(BIDS_ROOT),)
BIDS_INPUTS := $(shell find $(BIDS_ROOT) -path $(BIDS_ROOT)/derivatives -prune -o -type f \( -name '*.tsv' -o -name '*.json' \) -print | LC_ALL=C sort)
$(MANIFEST): $(BIDS_INPUTS) $(PYDEPS_analysis.io.bids_study) | $(VENV_STAMP)
	$(PY) -m analysis.io.bids_study --root $(BIDS_ROOT) --out $(STUDY_DIR) --task "$(BIDS_TASK)" --static-task "$(BIDS_STATIC_TASK)"
endif

# Remade when a source file, a data file a module declares (__data_files__) or the Makefile
# changes, and when a file it was made from is gone.
$(DEPS_MK): $(ANALYSIS_PY) $(NOTEBOOKS) Makefile $(wildcard $(DEPS_SOURCES)) $(if $(filter-out $(wildcard $(DEPS_SOURCES)),$(DEPS_SOURCES)),FORCE) | $(VENV_STAMP)
	$(PY) -m analysis.deps --out $@ --modules $(RUN_MODULES) --runner analysis.notebook --notebooks $(NOTEBOOKS)

# ---------------------------------------------------------------- data
data: $(DATA) ## generate the synthetic cohort and data-manifest.csv

$(DATA_STAMP): $(PYDEPS_analysis.cohort) params/cohort.yaml params/cohort_world.yaml | $(VENV_STAMP)
	mkdir -p $(@D)
	$(call job_stream,cohort,$(MANIFEST)) $(PY) -m analysis.cohort --params params/cohort.yaml --out $(@D) --manifest $(MANIFEST) $(COHORT_ARGS)
	touch $@

# The cohort as a BIDS-Motion dataset (docs/bids.md): tracksys-optical and tracksys-imu per
# recording, the TUG phases as events, acq_time in scans.tsv; checked by bids-validator-deno.
BIDS_DIR   := $(BUILD)/bids/cohort
BIDS_STAMP := $(BUILD)/bids/.cohort-exported
data-bids: $(BIDS_STAMP) ## the synthetic cohort as a BIDS-Motion dataset in $(BUILD)/bids/cohort (docs/bids.md)

$(BIDS_STAMP): $(DATA) $(PYDEPS_analysis.cohort.bids_export) params/cohort.yaml params/cohort_world.yaml | $(VENV_STAMP)
	rm -rf $(BIDS_DIR)
	$(call job_stream,bids,$(BIDS_DIR)) $(PY) -m analysis.cohort.bids_export --manifest $(MANIFEST) --out $(BIDS_DIR) --params params/cohort.yaml
	touch $@

# ---------------------------------------------------------------- per-subject stages
# $(1) = subject ID. Each stage is a papermill-executed notebook (+ HTML) that also writes
# its results file; both are one grouped target.
define SUBJECT_RULES
$(NB)/01_ingest/$(1).ipynb $(RES)/ingest/$(1).csv $(RES)/ingest/$(1)_exclusions.csv $(RES)/ingest/$(1)_gaps.csv &: notebooks/01_ingest.ipynb $(PARAMS)/$(1).yaml $(NBDEPS_01_ingest) $(DATA) | $(KERNEL)
	$$(RUN_NB) $$< $(NB)/01_ingest/$(1).ipynb --params-file $(PARAMS)/$(1).yaml $$(COMMON_P) $$(TRIALS_ARG)

$(BUILD)/opensim/$(1)/$(1)_scaled.osim: $(PYDEPS_analysis.opensim.stage_scale) $(OSIM_PARAMS) $(DATA) | $(VENV_STAMP)
	$$(call job,scale $(1),$$@) $$(PY) -m analysis.opensim.stage_scale --manifest $(MANIFEST) --subject $(1) --build-dir $(BUILD)

$(BUILD)/opensim/$(1)/ik.csv: $(BUILD)/opensim/$(1)/$(1)_scaled.osim $(PYDEPS_analysis.opensim.stage_ik) $(OSIM_PARAMS) $(RES)/ingest/$(1).csv | $(VENV_STAMP)
	$$(call job,ik $(1),$$@) $$(PY) -m analysis.opensim.stage_ik --manifest $(MANIFEST) --subject $(1) --trials $$(subst $$(space),$$(comma),$$(call trials_of,$(1))) \
	  --model $$< --build-dir $(BUILD) --inventory $(RES)/ingest/$(1).csv

$(NB)/02_simimu/$(1).ipynb $(RES)/simimu/$(1).csv &: notebooks/02_simimu.ipynb $(PARAMS)/$(1).yaml $(NBDEPS_02_simimu) $(RES)/ingest/$(1).csv | $(KERNEL)
	$$(RUN_NB) $$< $(NB)/02_simimu/$(1).ipynb --params-file $(PARAMS)/$(1).yaml $$(COMMON_P) $$(TRIALS_ARG)

$(NB)/03_pca/$(1).ipynb $(RES)/pca/$(1).csv $(RES)/pca/$(1)_series.csv &: notebooks/03_pca.ipynb $(PARAMS)/$(1).yaml $(NBDEPS_03_pca) $(RES)/ingest/$(1).csv $(BUILD)/opensim/$(1)/ik.csv | $(KERNEL)
	$$(RUN_NB) $$< $(NB)/03_pca/$(1).ipynb --params-file $(PARAMS)/$(1).yaml $$(COMMON_P) $$(TRIALS_ARG)

$(NB)/04_seel/$(1).ipynb $(RES)/seel/$(1).csv &: notebooks/04_seel.ipynb $(PARAMS)/$(1).yaml $(NBDEPS_04_seel) $(RES)/pca/$(1).csv | $(KERNEL)
	$$(RUN_NB) $$< $(NB)/04_seel/$(1).ipynb --params-file $(PARAMS)/$(1).yaml $$(COMMON_P) $$(TRIALS_ARG)

$(NB)/05_circumferential/$(1).ipynb $(RES)/circumferential/$(1).csv $(RES)/circumferential/$(1)_alpha.csv &: notebooks/05_circumferential.ipynb $(PARAMS)/$(1).yaml $(NBDEPS_05_circumferential) $(RES)/pca/$(1).csv | $(KERNEL)
	$$(RUN_NB) $$< $(NB)/05_circumferential/$(1).ipynb --params-file $(PARAMS)/$(1).yaml $$(COMMON_P) $$(TRIALS_ARG)

subject-$(1): $(foreach st,ingest simimu pca seel circumferential,$(RES)/$(st)/$(1).csv)
.PHONY: subject-$(1)
endef
$(foreach S,$(SUBJECTS),$(eval $(call SUBJECT_RULES,$(S))))

per_subject = $(foreach S,$(SUBJECTS),$(RES)/$(1)/$(S).csv)

subject: ## rerun one subject's chain: make subject SUBJECT=Y2 (then make all updates the pooled stages)
	@test -n "$(SUBJECT)" || { echo "error: make subject needs SUBJECT=<id>, one of: $(SUBJECTS)" >&2; exit 2; }
	@test -f $(PARAMS)/$(SUBJECT).yaml || { echo "error: $(PARAMS)/$(SUBJECT).yaml: unknown subject (known: $(SUBJECTS))" >&2; exit 2; }
	$(PROGRESS) start $(PROGRESS_FILE) --total $(call count_jobs,subject-$(SUBJECT))
	PROGRESS_FILE=$(PROGRESS_FILE) $(MAKE) --no-print-directory -j$(JOBS) --output-sync=target subject-$(SUBJECT)
	$(PROGRESS) summary $(PROGRESS_FILE) --read $(NB)/03_pca/$(SUBJECT).html --what "$(SUBJECT)'s PCA notebook; make all then updates the pooled stages and the front page"

ingest: $(call per_subject,ingest) ## ingest stage for every subject
subjects: $(foreach S,$(SUBJECTS),subject-$(S)) ## every per-subject stage

# ---------------------------------------------------------------- pooled stages
# Pooled notebooks go to $(PNB) (PNB, TABLES and FIGURES may point elsewhere, e.g. to
# regenerate the pooled outputs from the same per-subject results without touching tables/).
PNB ?= $(NB)
POOLED_P = $(COMMON_P) -p truth_source $(TRUTH) -p figures_dir $(FIGURES) -p tables_dir $(TABLES) -p subjects "$(call list,$(SUBJECTS))"

$(PNB)/06_opensim_report.ipynb $(TABLES)/ik_marker_errors.csv $(TABLES)/ik_marker_errors.md &: notebooks/06_opensim_report.ipynb $(NBDEPS_06_opensim_report) $(foreach S,$(SUBJECTS),$(BUILD)/opensim/$(S)/ik.csv) | $(KERNEL)
	$(RUN_NB) $< $(PNB)/06_opensim_report.ipynb $(POOLED_P)

figs = $(foreach f,$(1),$(FIGURES)/$(f).png $(FIGURES)/$(f).pdf $(FIGURES)/$(f).data.json)
TABLE1_OUT := $(TABLES)/table1.csv $(TABLES)/table1.md $(TABLES)/bland_altman.csv $(TABLES)/bland_altman.md \
              $(RES)/pooled/table1_both_truths.csv $(RES)/pooled/bland_altman_both_truths.csv $(RES)/pooled/bland_altman_by_subject.csv \
              $(call figs,fig2_knee_angle fig5a_bland_altman fig5b_bland_altman fig5c_bland_altman fig_datum_error)
$(PNB)/07_bland_altman.ipynb $(TABLE1_OUT) &: notebooks/07_bland_altman.ipynb $(NBDEPS_07_bland_altman) $(call per_subject,pca) $(call per_subject,seel) | $(KERNEL)
	$(RUN_NB) $< $(PNB)/07_bland_altman.ipynb $(POOLED_P) -p fig2_subject "$(FIG2_SUBJECT)" -p fig2_trial "$(or $(FIG2_TRIAL),0)" \
	  -p fig5_subjects "$(call list,$(FIG5_SUBJECTS))"

TABLE2_OUT := $(TABLES)/table2.csv $(TABLES)/table2.md $(TABLES)/table2_fit.csv $(TABLES)/table2_fit.md \
              $(TABLES)/table2_reduction_path.csv $(TABLES)/table2_reduction_path.md $(RES)/pooled/table2_fit.csv $(call figs,fig4_circumferential fig6_mixed_model)
$(PNB)/08_mixed_model.ipynb $(TABLE2_OUT) &: notebooks/08_mixed_model.ipynb $(NBDEPS_08_mixed_model) $(call per_subject,circumferential) $(call per_subject,pca) | $(KERNEL)
	$(RUN_NB) $< $(PNB)/08_mixed_model.ipynb $(POOLED_P) -p fig4_subject "$(FIG4_SUBJECT)" -p fig4_trial "$(or $(FIG4_TRIAL),0)"

$(PNB)/09_paper_vs_reproduction.ipynb $(TABLES)/paper_vs_reproduction.csv $(TABLES)/paper_vs_reproduction.md $(TABLES)/trial_accounting.csv $(TABLES)/trial_accounting.md &: notebooks/09_paper_vs_reproduction.ipynb $(NBDEPS_09_paper_vs_reproduction) $(TABLE1_OUT) $(TABLE2_OUT) $(TABLES)/ik_marker_errors.csv $(call per_subject,ingest) $(call per_subject,circumferential) data/paper/paper_numbers.csv data/paper/paper_table1.csv data/paper/paper_table2.csv | $(KERNEL)
	$(RUN_NB) $< $(PNB)/09_paper_vs_reproduction.ipynb $(POOLED_P) -p fig2_subject "$(FIG2_SUBJECT)" -p fig2_trial "$(or $(FIG2_TRIAL),0)" \
	  -p fig4_subject "$(FIG4_SUBJECT)" -p fig4_trial "$(or $(FIG4_TRIAL),0)"

POOLED := $(PNB)/00_example_hinge.ipynb $(PNB)/06_opensim_report.ipynb $(PNB)/07_bland_altman.ipynb $(PNB)/08_mixed_model.ipynb $(PNB)/09_paper_vs_reproduction.ipynb
pooled: $(POOLED) ## the pooled stages (tables and figures) from the per-subject results

# ---------------------------------------------------------------- example stage
$(PNB)/00_example_hinge.ipynb $(call figs,example_hinge) &: notebooks/00_example_hinge.ipynb $(NBDEPS_00_example_hinge) | $(KERNEL)
	$(RUN_NB) $< $(PNB)/00_example_hinge.ipynb -p figures_dir $(FIGURES) -p seed 7

# ---------------------------------------------------------------- beyond the paper (make methods)
# Orientation sources x axis estimators on every trial, the magnetic-disturbance curve (the
# generator rerun on a few trials) and the online axis (analysis/stages/methods.py). About
# 6 CPU-minutes on this machine, so not in make all (it would pass the 15-minute budget): a
# target of its own, run after make all; make check regenerates it too.
METHODS_OUT := $(TABLES)/methods.csv $(TABLES)/methods.md $(TABLES)/methods_disturbance.csv $(TABLES)/methods_disturbance.md \
               $(TABLES)/methods_online.csv $(TABLES)/methods_online.md $(RES)/pooled/methods_trials.csv \
               $(RES)/pooled/methods_online_trials.csv $(RES)/pooled/methods_timing.csv $(RES)/pooled/methods_disturbance_trials.csv \
               $(call figs,methods)
$(PNB)/10_methods.ipynb $(METHODS_OUT) &: notebooks/10_methods.ipynb $(NBDEPS_10_methods) $(call per_subject,ingest) $(foreach S,$(SUBJECTS),$(BUILD)/opensim/$(S)/ik.csv) $(wildcard $(PARAMS)/*.yaml) params/cohort.yaml params/cohort_world.yaml | $(KERNEL)
	$(RUN_NB) $< $(PNB)/10_methods.ipynb $(POOLED_P) -p params_dir $(PARAMS) -p jobs $(JOBS)

# rendered/ gets notebooks 10 and 11 from these targets (make all's publishing leaves them in
# place); a pattern rule with two targets makes both in one run
$(RENDERED)/%.ipynb $(RENDERED)/%.html: $(PNB)/%.ipynb $(PYDEPS_analysis.report.publish) | $(VENV_STAMP)
	$(call job,publish $*,$@) $(PY) -m analysis.report.publish $< --rendered $(RENDERED)

methods: $(PNB)/10_methods.ipynb $(RENDERED)/10_methods.ipynb ## beyond the paper: orientation sources, axis estimators, online axis (tables/methods*, figures/methods; after make all)

# ---------------------------------------------------------------- beyond the paper (make factorial)
# The designed factorial study (params/factorial.yaml, analysis/factorial/): every cell a trial
# generated in memory, computed on Dask (a LocalCluster of JOBS workers, or the cluster at
# DASK_SCHEDULER, unchanged) into the resumable Parquet dataset build/factorial/<design>/cells
# (an interrupted run continues where it stopped; a finished one does nothing), then the
# pooled notebook 11 (ANOVA, error surfaces, the mixed model refitted, hypothesis 2). The
# default design takes about 10 minutes on 2 cores; other designs publish with a suffix.
FACTORIAL_DIR   := $(BUILD)/factorial/$(FACTORIAL_DESIGN)
FACTORIAL_STAMP := $(FACTORIAL_DIR)/.complete
FACTORIAL_SUF   := $(if $(filter default,$(FACTORIAL_DESIGN)),,_$(FACTORIAL_DESIGN))
FACTORIAL_OUT   := $(foreach t,summary anova effects mixed_model,$(TABLES)/factorial$(FACTORIAL_SUF)_$(t).csv $(TABLES)/factorial$(FACTORIAL_SUF)_$(t).md) \
                   $(call figs,factorial$(FACTORIAL_SUF)_surfaces factorial$(FACTORIAL_SUF)_effects)
$(FACTORIAL_STAMP): params/factorial.yaml params/cohort.yaml params/cohort_world.yaml $(PYDEPS_analysis.factorial) | $(VENV_STAMP)
	$(call job_stream,factorial $(FACTORIAL_DESIGN),$(FACTORIAL_DIR)/cells) $(PY) -m analysis.factorial --design $(FACTORIAL_DESIGN) \
	  --out $(FACTORIAL_DIR) --jobs $(JOBS) $(if $(DASK_SCHEDULER),--scheduler $(DASK_SCHEDULER))
	touch $@
$(PNB)/11_factorial$(FACTORIAL_SUF).ipynb $(FACTORIAL_OUT) &: notebooks/11_factorial.ipynb $(NBDEPS_11_factorial) $(FACTORIAL_STAMP) data/paper/paper_table2.csv | $(KERNEL)
	$(RUN_NB) $< $(PNB)/11_factorial$(FACTORIAL_SUF).ipynb -p design_name $(FACTORIAL_DESIGN) -p dataset_dir $(FACTORIAL_DIR) \
	  -p figures_dir $(FIGURES) -p tables_dir $(TABLES) -p name_suffix "$(FACTORIAL_SUF)"

factorial: $(PNB)/11_factorial$(FACTORIAL_SUF).ipynb $(RENDERED)/11_factorial$(FACTORIAL_SUF).ipynb ## beyond the paper: the designed factorial study on Dask (tables/factorial_*, figures/factorial_*; DASK_SCHEDULER=tcp://host:8786 for a cluster)

# ---------------------------------------------------------------- front page and rendered/
# build/nb/index.html links every notebook, table and figure; $(RENDERED) gets the pooled
# notebooks and the chain of Figure 2's subject (analysis/report/index.py).
SUBJECT_STAGES := 01_ingest 02_simimu 03_pca 04_seel 05_circumferential
SUBJECT_NBS := $(foreach st,$(SUBJECT_STAGES),$(foreach S,$(SUBJECTS),$(NB)/$(st)/$(S).ipynb))
INDEX := $(NB)/index.html
$(INDEX) $(RENDERED)/README.md &: $(SUBJECT_NBS) $(POOLED) $(PYDEPS_analysis.report.index) | $(VENV_STAMP)
	$(call job,index,$(INDEX)) $(PY) -m analysis.report.index --nb $(NB) --pooled-nb $(PNB) --build $(BUILD) \
	  --tables $(TABLES) --figures $(FIGURES) --rendered $(RENDERED) --subjects "$(SUBJECTS)" --truth $(TRUTH) \
	  --fig2-subject "$(FIG2_SUBJECT)" --fig2-trial "$(or $(FIG2_TRIAL),0)" --publish "$(notdir $(basename $(POOLED)))" --out $(INDEX)

EVERYTHING := $(foreach S,$(SUBJECTS),subject-$(S)) $(POOLED) $(INDEX)

# The cohort first, on its own (its progress bar reaches the terminal), then every stage two at
# a time; one line per finished job ([k/N] [stage subject] time -> output), then a summary.
all: | $(VENV_STAMP) $(KERNEL) ## bootstrap .venv, then regenerate every figure, table and rendered notebook
	$(PROGRESS) start $(PROGRESS_FILE) --total $(call count_jobs,data _all)
	PROGRESS_FILE=$(PROGRESS_FILE) $(MAKE) --no-print-directory data
	PROGRESS_FILE=$(PROGRESS_FILE) $(MAKE) --no-print-directory -j$(JOBS) --output-sync=target _all
	$(PROGRESS) summary $(PROGRESS_FILE) --read $(INDEX) --outputs "$(FIGURES)/ $(TABLES)/ $(RENDERED)/"

_all: $(EVERYTHING)

# ---------------------------------------------------------------- checks
docs: docs/parameters.md ## regenerate docs/parameters.md from params/schema/*.schema.json

docs/parameters.md: $(wildcard params/schema/*.schema.json) $(PYDEPS_analysis.params) | $(VENV_STAMP)
	$(call job,docs,$@) $(PY) -m analysis.params docs --out $@

lint: | $(VENV_STAMP) ## ruff lint + format check
	$(PY) -m ruff check analysis tests bench
	$(PY) -m ruff format --check analysis tests bench

# The suite runs on JOBS pytest-xdist workers; --dist loadfile hands each test file whole to
# one worker, so a module's fixtures (a tiny cohort, a make run) are built once, in the order
# tests/conftest.py sorts the files (the notebook chain's first; --no-loadscope-reorder keeps it).
test: lint | $(VENV_STAMP) $(KERNEL) ## bootstrap .venv, then lint and run the whole test suite (JOBS workers)
	$(PY) -m pytest -q -n $(JOBS) --dist loadfile --no-loadscope-reorder

# make check: regenerate everything, then compare with the PUBLISHED outputs — what git has
# committed at $(CHECK_REF) (not the files make all has just rewritten), or, without a git
# checkout, a folder EXPECTED=<dir> holding the published tables/, figures/, data-manifest.csv.
CHECK     := $(BUILD)/check
CHECK_REF ?= HEAD
EXPECTED  ?=
check: | $(VENV_STAMP) $(KERNEL) ## make all, then compare tables, figures, cohort with the committed ones (git HEAD; EXPECTED=dir without git)
	$(MAKE) --no-print-directory -j$(JOBS) --output-sync=target _all
	$(MAKE) --no-print-directory methods
	$(MAKE) --no-print-directory factorial
	rm -rf $(CHECK)
	$(if $(GENERATE),$(PY) -m analysis.cohort --params params/cohort.yaml --out $(CHECK)/cohort/build/data/synthetic \
	  --manifest $(CHECK)/cohort/data-manifest.csv --no-progress $(COHORT_ARGS))
	$(PY) -m analysis.report.verify --tables $(TABLES) --figures $(FIGURES) \
	  $(if $(EXPECTED),--expected $(EXPECTED),--ref $(CHECK_REF) --workdir $(CHECK)/expected) \
	  $(if $(GENERATE),--manifest $(CHECK)/cohort/data-manifest.csv) --rendered $(RENDERED)

bench: | $(VENV_STAMP) ## benchmarks (medians of repeated runs) into build/bench/benchmarks.csv and .md
	$(PY) bench/run.py --out $(BUILD)/bench $(BENCH_ARGS)

clean: ## remove build/ (keeps .venv, figures/, tables/, rendered/)
	rm -rf $(BUILD)

distclean: clean ## also remove .venv
	rm -rf $(VENV)
