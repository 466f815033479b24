# The plot_*.py scripts are the documentation's gallery (docs/site, sphinx-gallery runs them
# at every build): pytest's --doctest-modules would import, i.e. run, them; nothing to test.
collect_ignore_glob = ["plot_*.py"]
