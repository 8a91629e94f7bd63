# ricecal — make targets. Set-up on a fresh Debian machine: `make setup`, then `make test`.
PYTHON ?= python3
SUDO   := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
WORKERS ?=
RUN    := ricecal run $(if $(WORKERS),--workers $(WORKERS))
# The tests run in one process per core (pytest-xdist), one test file per process, so a file's
# shared fixtures are made once; TEST_JOBS=0 runs them in this process.
TEST_JOBS ?= auto
PYTEST_JOBS := $(if $(filter 0,$(TEST_JOBS)),,-n $(TEST_JOBS) --dist loadfile)

.PHONY: setup setup-liggghts setup-python test test-fast campaign-single-hwr campaign-single-dwr \
        campaign-ci campaign-quick dt-study dt-check-40g speed-check-40g proof-targets-hwr campaign-hwr campaign-dwr campaign-multiview-hwr campaign-multiview-dwr paper-campaign paper-compare paper-table diagnose-proof bench \
        bench-full speed-check calibration-records diagnose-independent diagnose-mid diagnose-detect-bench two-decks-clump clean help

help:
	@echo "make setup      install LIGGGHTS (Debian package 'liggghts') and ricecal"
	@echo "make test       run the test suite (real LIGGGHTS at small particle counts)"
	@echo "make campaign-single-hwr / campaign-single-dwr   one full 40 g run (~25-45 min on one core)"
	@echo "make campaign-ci / campaign-quick   the calibration chain, small rig (<= 10 min) / mid-size (<= 30 min)"
	@echo "make campaign-hwr / campaign-dwr    the paper's calibration chain at 40 g (~11-12 h on 2 cores)"
	@echo "make campaign-multiview-hwr / -dwr  the same chains on the multi-view AOR (the same runs, kept with their piles)"
	@echo "make dt-study   the 16 g rig at the HWR calibrated point at four time steps, 5 seeds each (docs/timestep/)"
	@echo "make speed-check-40g   reuse_fill against the default deck at the DWR 40 g verification point, 5 seeds (docs/measurements/)"
	@echo "make dt-check-40g   the 40 g HWR verification point at 0.125 and 0.25, 3 seeds (docs/timestep/40g/; ~4 core-h)"
	@echo "make calibration-records   archive both campaigns' finished runs and their reports into"
	@echo "                      docs/calibration/<rice>/ (runs nothing; commit them as a campaign goes;"
	@echo "                      a run that finishes meanwhile is archived and reported too; a verified"
	@echo "                      campaign also gets its material/, ricecal export of the records)"
	@echo "make paper-campaign   the paper's Table 6 and verification settings and the modelling variants at 40 g"
	@echo "                      (campaigns/paper/*.yaml: 70 runs of 7-67 min each on one core; 20.6 core-hours measured)"
	@echo "make paper-compare    paper-campaign, then the table and plot against the paper (docs/paper-comparison/)"
	@echo "make paper-table      the table and plot from the run store plus the committed records"
	@echo "                      (docs/paper-comparison/runs.csv) for what the store lacks; runs nothing (~1 min)"
	@echo "make bench / bench-full   the deck against a naive one (small rig) / the speed options at 40 g"
	@echo "make speed-check      each speed option against the default deck on the 16 g rig, three seeds"
	@echo "make diagnose-proof   the proof cases: synthetic recordings with concealed effects, diagnosed"
	@echo "                      (campaigns/diagnose/: reports in docs/diagnose/<case>/)"
	@echo "make diagnose-independent   the independent lab's recordings (campaigns/independent/), diagnosed"
	@echo "                      with the shipped design (reports in docs/diagnose/independent-<case>/)"
	@echo "make diagnose-mid     the independent lab on the 16 g mid rig, diagnosed with campaigns/diagnose/mid.yaml"
	@echo "                      (reports and the lab's truth in docs/diagnose/mid-<case>/; ~2 core-hours a case)"
	@echo "make diagnose-detect-bench   the bench null case with every candidate probed (what the bench can see)"
	@echo "make two-decks-clump   the lab's mid-rig null case at 5 and at 9 spheres beside ricecal's deck (~1 core-hour)"

setup: setup-liggghts setup-python

setup-liggghts:
	@if command -v liggghts >/dev/null 2>&1; then echo "liggghts: $$(command -v liggghts)"; else \
	  $(SUDO) apt-get update && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y --no-install-recommends liggghts; fi

setup-python:
	$(PYTHON) -m pip install --upgrade pip >/dev/null
	$(PYTHON) -m pip install -e '.[test]'

test:
	$(PYTHON) -m pytest -q $(PYTEST_JOBS) --durations=15

test-fast:
	$(PYTHON) -m pytest -q $(PYTEST_JOBS) -m "not liggghts"

campaign-single-hwr:
	$(RUN) campaigns/single-hwr.yaml

campaign-single-dwr:
	$(RUN) campaigns/single-dwr.yaml

clean:
	rm -rf runs/test-small .pytest_cache

# The calibration chain (ricecal.campaign): PB -> steepest ascent -> CCD -> target -> verification.
# A rerun continues where it stopped. hwr/dwr are full 40 g scale (~10-16 h on 2 cores); quick is
# small scale (<= 30 min on 2 cores); ci is the small CI rig (<= 10 min on 2 cores).
# The committed records (docs/calibration/<rice>/runs) are restored into the run store first, so a
# fresh clone continues where the records stop instead of running them again (a run already in the
# store is left as it is).
campaign-hwr campaign-dwr: campaign-%:
	@if [ -d docs/calibration/$*/runs ]; then ricecal restore docs/calibration/$*/runs campaigns/$*.yaml; fi
	$(RUN) campaigns/$*.yaml

# The same chains on the multi-view AOR (campaigns/multiview/): the same run store and state points;
# the front-view records are restored first (with their kept piles, where they have them).
campaign-multiview-hwr campaign-multiview-dwr: campaign-multiview-%:
	@if [ -d docs/calibration/$*/runs ]; then ricecal restore docs/calibration/$*/runs campaigns/multiview/$*.yaml; fi
	$(RUN) campaigns/multiview/$*.yaml

# A campaign's records whose verification (and refinement, where one ran) finished: its material is exported.
verified = { grep -q '"rel_error_of_mean_pct"' $(1)/verification.json 2>/dev/null && \
             ! grep -q '"stopped": true' $(1)/refinement.json 2>/dev/null; }

calibration-records:
	for c in hwr dwr; do \
	  ls runs/$$c/*/result.json >/dev/null 2>&1 || continue; \
	  ricecal archive campaigns/$$c.yaml docs/calibration/$$c/runs || exit 1; \
	  missing=$$(for h in $$(ls docs/calibration/$$c/runs); do [ -f runs/$$c/$$h/result.json ] || echo $$h; done | wc -l); \
	  if [ "$$missing" -gt 0 ]; then \
	    echo "runs/$$c lacks $$missing of its committed records (being run again): its reports stay as committed"; \
	    eval "skip_$$c=1"; continue; fi; \
	  ricecal report campaigns/$$c.yaml --out docs/calibration/$$c || exit 1; \
	  while ricecal archive campaigns/$$c.yaml docs/calibration/$$c/runs | grep -qv '^0 run record'; do \
	    ricecal report campaigns/$$c.yaml --out docs/calibration/$$c || exit 1; \
	  done; \
	  if [ -d runs/$$c/campaign-multiview ]; then \
	    ricecal archive campaigns/multiview/$$c.yaml docs/calibration/$$c/runs && \
	    ricecal report campaigns/multiview/$$c.yaml --out docs/calibration/$$c/multiview || exit 1; fi; \
	  if $(call verified,docs/calibration/$$c/multiview); then \
	    src=docs/calibration/$$c/multiview; design=campaigns/multiview/$$c.yaml; \
	  elif $(call verified,docs/calibration/$$c); then src=docs/calibration/$$c; design=campaigns/$$c.yaml; \
	  else src=; fi; \
	  if [ -n "$$src" ]; then rm -rf docs/calibration/$$c/material; \
	    ricecal export $$design --from-campaign $$src --out docs/calibration/$$c/material >/dev/null || exit 1; fi; \
	done; \
	if ls runs/hwr/*/result.json >/dev/null 2>&1 && [ -z "$$skip_hwr" ]; then \
	  ricecal report campaigns/archive/hwr-first-ccd.yaml --out docs/calibration/hwr/first-ccd || exit 1; fi; \
	ricecal second-measurement docs/calibration/hwr docs/calibration/dwr --update docs/calibration/second-measurement.md; \
	ricecal beverloo docs/calibration/hwr docs/calibration/dwr --update docs/calibration/beverloo.md; \
	ricecal calibrated-readme README.md --records docs/calibration

# Is the physics converged in the time step? The 16 g rig at the HWR calibrated point, five seeds at
# 0.125, 0.25, 0.32 and 0.5 of the Rayleigh time; its tables and the run records go to docs/timestep/.
dt-study:
	ricecal dt-study campaigns/timestep/hwr-16g.yaml --out docs/timestep --no-progress $(if $(WORKERS),--workers $(WORKERS)); \
	rc=$$?; ricecal archive campaigns/timestep/hwr-16g.yaml docs/timestep/runs; exit $$rc

# The speed options at 40 g on the multi-view AOR: the default deck (the DWR multi-view verification's own
# runs, restored) against reuse_fill at five verification seeds; table and new records to docs/measurements/.
speed-check-40g:
	ricecal restore docs/calibration/dwr/runs campaigns/speed/verify-dwr.yaml
	@if [ -d docs/measurements/speed-40g-runs ]; then ricecal restore docs/measurements/speed-40g-runs campaigns/speed/verify-dwr.yaml; fi
	ricecal speed-check campaigns/speed/verify-dwr.yaml --options default "reuse fill" --ranks 1 \
	  $(if $(WORKERS),--workers $(WORKERS)) > runs/speed/verify-dwr.txt; rc=$$?; \
	  grep -v '^runs: ' runs/speed/verify-dwr.txt > docs/measurements/speed-check-40g-dwr.txt; \
	  cp runs/speed/verify-dwr/speed-check.csv docs/measurements/speed-check-40g-dwr.csv 2>/dev/null; \
	  ricecal archive campaigns/speed/verify-dwr.yaml docs/measurements/speed-40g-runs >/dev/null; \
	  for h in $$(ls docs/measurements/speed-40g-runs); do [ -d docs/calibration/dwr/runs/$$h ] && rm -rf docs/measurements/speed-40g-runs/$$h; done; \
	  exit $$rc

# The 40 g check of the time step: the HWR verification point at 0.125 and 0.25, three seeds (the 0.25
# runs are the state points of the committed verification runs, run again to keep their piles);
# records to docs/timestep/40g/.
dt-check-40g:
	ricecal dt-study campaigns/timestep/hwr-40g.yaml --dt 0.125 0.25 --out docs/timestep/40g --no-progress \
	  $(if $(WORKERS),--workers $(WORKERS)); \
	rc=$$?; ricecal archive campaigns/timestep/hwr-40g.yaml docs/timestep/40g/runs; exit $$rc

# Several targets at 40 g, proven on a concealed truth: a synthetic HWR lab (3 repeats, photographs and
# balance) calibrated with the committed HWR CCD runs and the AOR, discharge rate and pile height as targets.
proof-targets-hwr:
	[ -f docs/proof/hwr/recording/recording.yaml ] || \
	  ricecal synth campaigns/proof/hwr-truth.yaml docs/proof/hwr/recording --no-progress $(if $(WORKERS),-j $(WORKERS))
	ricecal archive campaigns/proof/hwr-truth.yaml docs/proof/hwr/truth-runs
	ricecal restore docs/calibration/hwr/runs campaigns/proof/hwr-targets.yaml
	@if [ -d docs/proof/hwr/runs ]; then ricecal restore docs/proof/hwr/runs campaigns/proof/hwr-targets.yaml; fi
	$(RUN) campaigns/proof/hwr-targets.yaml; rc=$$?; \
	  ricecal archive campaigns/proof/hwr-targets.yaml docs/proof/hwr/runs >/dev/null; \
	  for h in $$(ls docs/proof/hwr/runs); do [ -d docs/calibration/hwr/runs/$$h ] && rm -rf docs/proof/hwr/runs/$$h; done; \
	  exit $$rc
	ricecal report campaigns/proof/hwr-targets.yaml --out docs/proof/hwr/report --truth campaigns/proof/hwr-truth.yaml

campaign-quick:
	$(RUN) campaigns/quick.yaml

campaign-ci:
	$(RUN) campaigns/ci.yaml

bench:
	ricecal bench campaigns/bench.yaml

# One 40 g run of each rice at the paper's calibrated point: the default deck against the fast one
# (dt_fraction auto, a shared fill) side by side, then the fast one on 2 MPI ranks (~2-3 h on 2 cores;
# a rerun reuses the runs). RANKS=1 leaves MPI out.
RANKS ?= 2
bench-full:
	ricecal bench-full campaigns/speed/full-hwr.yaml campaigns/speed/full-dwr.yaml --ranks $(RANKS)

# Does each speed option keep the physics? Three seeds on the 16 g mid rig, every option against the
# default deck (~1 h on 2 cores).
speed-check:
	ricecal speed-check campaigns/speed/mid.yaml --ranks $(RANKS)

# The paper comparison: LIGGGHTS at the paper's settings against the paper's EDEM AORs. All the files share one
# run store (runs/paper), so a rerun runs only what is missing. paper-compare runs nothing itself:
# `ricecal paper-compare campaigns/paper/*.yaml` alone tabulates whatever is done ("not run" rows).
# Every file in campaigns/paper/ belongs to the comparison (tests/test_paper_compare.py checks each).
PAPER_CAMPAIGNS := $(sort $(wildcard campaigns/paper/*.yaml))
PAPER_OUT ?= docs/paper-comparison

# every file is run even if one has a failed run (exit 3); the exit code is the last non-zero one
paper-campaign:
	@rc=0; for f in $(PAPER_CAMPAIGNS); do echo "== $$f"; $(RUN) $$f || rc=$$?; \
	  [ $$rc -ge 128 ] && exit $$rc; done; exit $$rc

# the table is written even when some runs failed (they are shown as failed); then the exit code
paper-compare:
	@rc=0; $(MAKE) --no-print-directory paper-campaign || rc=$$?; [ $$rc -ge 128 ] && exit $$rc; \
	  ricecal paper-compare --out $(PAPER_OUT) $(PAPER_CAMPAIGNS) && exit $$rc

# The committed records (runs.csv) stand in for the runs this machine's store lacks (ricecal.paper_archive):
# the document regenerates without the ~30 core-hours; the store's own results always win.
paper-table:
	ricecal paper-compare --archive $(PAPER_OUT)/runs.csv --out $(PAPER_OUT) $(PAPER_CAMPAIGNS)

# The diagnose proof cases: each truth becomes a recording (ricecal synth, its physics stated nowhere), then
# `ricecal diagnose` calibrates the base model to it and names (or not) the missing physics.
# A case with a truth-<case>-check.yaml (the same lab at another fill mass) also gets that
# recording, passed as --check: predicted, never fitted.
DIAGNOSE_CASES ?= null plate moist cohesion wall drop broken epsd2
diagnose-proof:
	@rc=0; for c in $(DIAGNOSE_CASES); do echo "== $$c"; chk=""; \
	  if [ -f campaigns/diagnose/truth-$$c-check.yaml ]; then chk="--check runs/diagnose/rec-$$c-check"; \
	    ricecal synth campaigns/diagnose/truth-$$c-check.yaml runs/diagnose/rec-$$c-check \
	      $(if $(WORKERS),-j $(WORKERS)) --no-progress || rc=$$?; fi; \
	  ricecal synth campaigns/diagnose/truth-$$c.yaml runs/diagnose/rec-$$c $(if $(WORKERS),-j $(WORKERS)) --no-progress && \
	  ricecal diagnose runs/diagnose/rec-$$c --design campaigns/diagnose/design.yaml --out docs/diagnose/$$c $$chk \
	    $(if $(WORKERS),-j $(WORKERS)) --no-progress || rc=$$?; [ $$rc -ge 128 ] && exit $$rc; done; \
	  ricecal diagnose-index docs/diagnose campaigns/diagnose $(DIAGNOSE_CASES); exit $$rc

# The independent lab's recordings (campaigns/independent: a deck, clump, gate, camera and balance
# ricecal did not write), each diagnosed with the shipped design; reports in docs/diagnose/independent-<case>.
INDEPENDENT_CASES ?= null plate cohesion wet wall bouncy
# The wall case also has a check recording of the same lab on a funnel with a 20 mm tube, never
# fitted (at 30 mm the piles lie too flat to photograph a flank).
diagnose-independent:
	@rc=0; for c in $(INDEPENDENT_CASES); do echo "== $$c"; check=; \
	  if [ $$c = wall ]; then \
	    $(PYTHON) campaigns/independent/lab.py wall runs/independent/wall-tube20 --tube-mm 20 >/dev/null || exit 1; \
	    check="--check runs/independent/wall-tube20"; fi; \
	  $(PYTHON) campaigns/independent/lab.py $$c runs/independent/$$c >/dev/null && \
	  ricecal diagnose runs/independent/$$c --design campaigns/diagnose/design.yaml $$check \
	    --out docs/diagnose/independent-$$c $(if $(WORKERS),-j $(WORKERS)) --no-progress && \
	  cp runs/independent/$$c-truth.json docs/diagnose/independent-$$c/truth.json || rc=$$?; \
	  [ $$rc -ge 128 ] && exit $$rc; done; \
	  ricecal diagnose-index docs/diagnose campaigns/diagnose $(DIAGNOSE_CASES); exit $$rc

# The independent lab on the 16 g mid rig, where the pile stands at ~25 deg and the outlet flows steadily:
# its base physics near HWR's calibration (friction_rr 0.5, rolling_rr 0.015), each case diagnosed with
# campaigns/diagnose/mid.yaml (every candidate probed); reports and the lab's truth in docs/diagnose/mid-<case>,
# the lab's recordings (photos, balance curves) in docs/diagnose/mid-recordings/ (restored from there, not run again).
MID_CASES ?= null plate cohesion wall bouncy
MID_LAB = --fill-g 16 --tube-mm 50 --outlet-height-mm 25 --top-mm 80 --base mu_rr=0.5 --base mur_rr=0.015
diagnose-mid:
	@if [ -d docs/diagnose/mid-runs ]; then ricecal restore docs/diagnose/mid-runs campaigns/diagnose/mid.yaml; fi
	@rc=0; for c in $(MID_CASES); do echo "== mid $$c"; rec=docs/diagnose/mid-recordings; \
	  if [ -f $$rec/$$c/recording.yaml ] && [ ! -f runs/independent/mid-$$c/recording.yaml ]; then \
	    mkdir -p runs/independent && cp -r $$rec/$$c runs/independent/mid-$$c && \
	    cp $$rec/$$c-truth.json runs/independent/mid-$$c-truth.json; fi; \
	  { [ -f runs/independent/mid-$$c/recording.yaml ] || \
	    $(PYTHON) campaigns/independent/lab.py $$c runs/independent/mid-$$c $(MID_LAB) >/dev/null; } && \
	  mkdir -p $$rec && rm -rf $$rec/$$c && cp -r runs/independent/mid-$$c $$rec/$$c && \
	  cp runs/independent/mid-$$c-truth.json $$rec/$$c-truth.json && \
	  ricecal diagnose runs/independent/mid-$$c --design campaigns/diagnose/mid.yaml \
	    --out docs/diagnose/mid-$$c $(if $(WORKERS),-j $(WORKERS)) --no-progress && \
	  cp runs/independent/mid-$$c-truth.json docs/diagnose/mid-$$c/truth.json || rc=$$?; \
	  ricecal archive campaigns/diagnose/mid.yaml docs/diagnose/mid-runs >/dev/null; \
	  [ $$rc -ge 128 ] && exit $$rc; done; \
	  ricecal diagnose-index docs/diagnose campaigns/diagnose $(DIAGNOSE_CASES); exit $$rc

# The clump's share of a two-deck difference: the lab's null case on the mid rig at its own 5-sphere clump
# and at ricecal's 9 spheres, each beside ricecal's deck at the same physics (friction_rr 0.5, rolling_rr
# 0.015, where the funnel flows); the lab's recordings, truths and piles, ricecal's runs and the table
# in docs/independent/two-decks/ (hwr-point/, lab/, runs/).
TWO_DECKS = docs/independent/two-decks
two-decks-clump:
	@mkdir -p $(TWO_DECKS)/lab
	@for c in mid-null:5 mid9-null:9; do r=$${c%%:*}; n=$${c##*:}; \
	  if [ -f $(TWO_DECKS)/lab/$$r/recording.yaml ] && [ ! -f runs/independent/$$r/recording.yaml ]; then \
	    mkdir -p runs/independent && cp -r $(TWO_DECKS)/lab/$$r $(TWO_DECKS)/lab/$$r-piles runs/independent/ && \
	    cp $(TWO_DECKS)/lab/$$r-truth.json runs/independent/; fi; \
	  [ -f runs/independent/$$r/recording.yaml ] || \
	    $(PYTHON) campaigns/independent/lab.py null runs/independent/$$r --spheres $$n $(MID_LAB) >/dev/null || exit 1; done
	@if [ -d $(TWO_DECKS)/runs ]; then ricecal restore $(TWO_DECKS)/runs campaigns/independent/ricecal-deck-hwr.yaml; fi
	ricecal predict runs/independent/mid-null runs/independent/mid9-null --design campaigns/independent/ricecal-deck-hwr.yaml \
	  --out $(TWO_DECKS)/hwr-point $(if $(WORKERS),-j $(WORKERS)) --no-progress
	$(PYTHON) campaigns/independent/two_decks.py runs/independent/mid-null runs/independent/mid9-null \
	  --predicted $(TWO_DECKS)/hwr-point --store runs/independent/ricecal --out $(TWO_DECKS)/hwr-point
	ricecal archive campaigns/independent/ricecal-deck-hwr.yaml $(TWO_DECKS)/runs >/dev/null
	for r in mid-null mid9-null; do rm -rf $(TWO_DECKS)/lab/$$r $(TWO_DECKS)/lab/$$r-piles; \
	  cp -r runs/independent/$$r runs/independent/$$r-piles $(TWO_DECKS)/lab/ && \
	  cp runs/independent/$$r-truth.json $(TWO_DECKS)/lab/; done

# The bench rig's null case again with every candidate probed: the bench's row of what each rig can see.
diagnose-detect-bench:
	ricecal synth campaigns/diagnose/truth-null.yaml runs/diagnose/rec-null $(if $(WORKERS),-j $(WORKERS)) --no-progress
	ricecal diagnose runs/diagnose/rec-null --design campaigns/diagnose/design.yaml --probe-all --out docs/diagnose/null \
	  $(if $(WORKERS),-j $(WORKERS)) --no-progress
	ricecal diagnose-index docs/diagnose campaigns/diagnose $(DIAGNOSE_CASES)
