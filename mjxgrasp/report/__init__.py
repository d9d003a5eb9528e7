"""What the pipeline's results become for people: the HTML report and its parts.

  tables      the results tables of `experiments/erg_tables.py`: read, checked, summarised
  plots       bar charts of the summaries (PNG)
  pictures    tested grasps replayed in MuJoCo C and rendered (the paper's Figs. 9-11)
  provenance  which commit computed the results, which holds them, which drew the page
  html        the page itself (`write_report`), from all of the above
"""
