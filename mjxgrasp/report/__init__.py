"""What the pipeline's results become for people and for other tools: the HTML report and its
parts, and the grasp dataset files.

  tables      the results tables of `experiments/erg_tables.py`: read, checked, summarised
  plots       bar charts of the summaries (PNG)
  pictures    tested grasps replayed in MuJoCo C and rendered (the paper's Figs. 9-11)
  provenance  which commit computed the results, which holds them, which drew the page
  html        the page itself (`write_report`), from all of the above
  grasp_dataset  grasps and their outcomes as a grasp dataset in the ACRONYM / GraspGen layout
              (`mjxgrasp export`), and the same layout read back from other planners
              (`mjxgrasp evaluate --grasps G.npz|G.h5`)
"""
