site_name: oculomotor-env
site_description: The bilaminar active-pulley human eye plant in MuJoCo, for oculomotor research and reinforcement learning
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.details
hooks:
  - scripts/mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            force_inspection: true
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            show_signature_annotations: true
            filters: ["!^_"]
            heading_level: 2
exclude_docs: |
  *.db
  ol_gl_study_v2/trials/
  ol_gl_study_v2/conclusion.md
  ol_gl_study_v3/trials/
  ol_gl_study_v3/conclusion.md
  listing_variant_study/trials/
  listing_variant_study/conclusion.md
  benchmark/bench/bench_before_*.md
# reached from the Clinical scenarios page's tables, too many for the nav
not_in_nav: |
  clinic/*/dynamics_*/report.md
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The plant: plant.md
  - The controller: controller.md
  - Environments: environments.md
  - Training and pretrained agents: training.md
  - Evaluation and the benchmark: evaluation.md
  - Reproduction of the paper: reproduction.md
  - Clinical scenarios: clinic.md
  - "The four-recti variant": variant.md
  - Physiology: physiology.md
  - Performance: performance.md
  - Numerics: numerics.md
  - Reliability: reliability.md
  - Known limitations: limitations.md
  - Results (written by the commands):
      - Reproduction report: reproduction/report.md
      - Calibration report: calibration/report.md
      - "Who carries the fixation load, and why": load_sharing/report.md
      - "Why the learned agents co-contract (the OL/GL study v2's agents)": effort_diagnosis/report.md
      - Benchmark commands: benchmark/README.md
      - "Comparison: Saccade-v0": benchmark/comparison_saccade/comparison.md
      - "Comparison: Fixation-v0": benchmark/comparison_fixation/comparison.md
      - "Comparison: Saccade-v0, four-recti variant": benchmark/comparison_saccade_four_recti/comparison.md
      - "Binocular checks: the QP": binocular_checks/qp/report.md
      - "Binocular checks: the binocular saccade agent": binocular_checks/agent/report.md
      - "Pursuit checks: the QP": pursuit_checks/qp/report.md
      - "Pursuit checks: the pursuit agent": pursuit_checks/agent/report.md
      - "Hess chart: healthy": clinic/healthy/report.md
      - "Hess chart: abducens_palsy_complete": clinic/abducens_palsy_complete/report.md
      - "Hess chart: abducens_palsy_partial": clinic/abducens_palsy_partial/report.md
      - "Hess chart: lr_superior_compartment_palsy": clinic/lr_superior_compartment_palsy/report.md
      - "Compartmental against whole-muscle LR palsy": clinic/compartmental/report.md
      - "Hess chart: trochlear_palsy": clinic/trochlear_palsy/report.md
      - "Hess chart: oculomotor_palsy": clinic/oculomotor_palsy/report.md
      - "Hess chart: mr_recession_6mm": clinic/mr_recession_6mm/report.md
      - "Hess chart: lr_resection_6mm": clinic/lr_resection_6mm/report.md
      - Bench: benchmark/bench/bench.md
      - "OL/GL emergence study (v3): efficient learners": ol_gl_study_v3/report.md
      - "OL/GL study v3: the QP on the agents' reward": ol_gl_study_v3/effort/report.md
      - "OL/GL emergence study (v2)": ol_gl_study_v2/report.md
      - "Listing's law from the plant": listing/report.md
      - "Listing's law under learned control, variant against default": listing_variant_study/report.md
      - "Four-recti variant against the default plant": variant/report.md
      - "Direction-specific capacity: what it would take": capacity/report.md
      - "Four-recti variant: reproduction": variant/reproduction_four_recti/report.md
      - "Four-recti variant: reproduction of the default plant beside it": variant/reproduction_horizontal/report.md
      - "OL/GL study v1 (superseded)": ol_gl_study.md
      - "OL/GL study v2: pilot report": ol_gl_study_v2_pilot/report.md
      - "OL/GL study v2: pilot notes": ol_gl_study_v2_pilot/NOTES.md
  - API reference:
      - Plant and parameters: api/plant.md
      - Environments: api/envs.md
      - Controllers and agents: api/agents.md
      - Analysis, training, CLI: api/analysis.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
