site_name: mjxgrasp
site_description: Grasp hypotheses from stereo images (Early Reactive Grasping, Integration of Visual Cues), executed in MuJoCo (C, MJX, Warp)
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
markdown_extensions:
  - tables
  - toc:
      permalink: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Reading the papers: readings.md
  - Architecture: architecture.md
  - Commands: commands.md
  - Scene files: scenes.md
  - Grasp datasets: datasets.md
  - Engines: engines.md
  - Running on a cluster: cluster.md
  - Results:
      - results/index.md
      - The first paper's tables: results/erg-tables.md
      - Learned ranking: results/learned-ranking.md
      - The reflex loop: results/reflex.md
      - Novel objects: results/novel-objects.md
      - The second paper: results/ivc.md
      - MJX and MuJoCo C: results/mjx-vs-c.md
      - Performance: results/performance.md
  - Development: development.md
