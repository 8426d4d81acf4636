# The documentation site: `make docs` (mkdocs build --strict into out/site); tests/test_docs.py
# builds it too. Env pages and the reference pages are generated from the code's docstrings
# by docs/hooks/generate.py; the reference results' figures come from baselines/results/.
site_name: phri_envs
site_description: Gymnasium environments on MuJoCo for physical human-robot interaction safety
docs_dir: docs
# Pages as <name>.html, not <name>/index.html: the built site (out/site) then works opened
# from the file system (file://) as well as served (make docs-serve).
use_directory_urls: false
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/generate.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your first trained policy: first-policy.md
  - Environments:
      - envs/kr5collab-v1.md
      - envs/lwr4energy-v1.md
      - envs/kr5humanadversary-v1.md
      - envs/lwr4humanadversary-v1.md
      - Rendering: rendering.md
  - Metrics: metrics.md
  - Scripted humans: humans.md
  - Shields around your policy: shields.md
  - Where the detectors fail: detection_map.md
  - Reproductions: reproductions.md
  - Benchmark (phri-bench): benchmark.md
  - Benchmark your own controller: plugins.md
  - Training an adversary: adversary.md
  - Red-teaming by search: redteam.md
  - Speed and vector envs: speed.md
  - Adding a robot or a scenario: extending.md
  - Sources:
      - sources/index.md
      - The papers: sources/papers.md
      - KUKA KR5 and ATI Mini45: sources/kr5.md
      - KUKA LWR4: sources/lwr4.md
      - ISO/TS 15066: sources/iso_ts15066.md
      - ISO 13855: sources/iso_13855.md
      - The human model: sources/human.md
  - Reference (docstrings):
      - reference/safety_info.md
      - reference/contacts.md
      - reference/energy.md
      - reference/distance.md
      - reference/depth_sensing.md
      - reference/iso_ts15066.md
      - reference/detection_scoring.md
      - reference/adversary_scoring.md
      - reference/detector_shield.md
      - reference/energy_shield.md
      - reference/scenarios.md
      - reference/feasibility.md
      - reference/phri_bench.md
      - reference/substeps.md
      - reference/limb_springs.md
      - reference/vector.md
  - Reference results: results/summary.md
