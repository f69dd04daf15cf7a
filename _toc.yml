format: jb-book
root: book/intro
parts:
  - caption: Model
    chapters:
      - file: notebooks/01_model
      - file: notebooks/02_codegen
  - caption: Simulation
    chapters:
      - file: notebooks/03_controllers
  - caption: The paper's cases
    chapters:
      - file: notebooks/11_case1
      - file: notebooks/12_case2
      - file: notebooks/13_case3
      - file: notebooks/14_case4
  - caption: Verdicts
    chapters:
      - file: notebooks/20_scorecard
      - file: notebooks/21_assumptions
      - file: notebooks/22_errata
  - caption: Stability
    chapters:
      - file: notebooks/30_stability
      - file: notebooks/31_sampling
      - file: notebooks/32_discretization
  - caption: Interactive
    chapters:
      - file: notebooks/40_interactive
  - caption: Deployment
    chapters:
      - file: notebooks/50_export_c
  - caption: Where each claim holds
    chapters:
      - file: notebooks/60_maps
      - file: notebooks/61_montecarlo
      - file: notebooks/62_tuning
  - caption: Appendix
    chapters:
      - file: notebooks/70_history
  - caption: Back matter
    chapters:
      - file: book/glossary
      - file: book/api
      - file: book/references
