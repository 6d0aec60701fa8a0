# isac_report: the figures (bands over runs, CSV, gnuplot) and the comparison table of
# `isac figures` (no Torch).
add_library(isac_report figure.cpp comparison.cpp)
target_link_libraries(isac_report PUBLIC isac_sim isac_scripted)
isac_project_target(isac_report)
