# The convergence of one `r2r-sim run` as four stacked panels against the operation k:
#   J (log); NRMSE_z (log); v_c; theta-hat_j / theta_j,true of every adapted component j.
# Reads operations.csv (one header line; columns are found by name, so added columns do not break it; an empty
# field, e.g. v_c without an impact, is a missing value).
#
# Usage: gnuplot -c convergence.gp CSV PNG "J1 J2 ..." TITLE
#   CSV, PNG    input and output paths
#   J1 J2 ...   the adapted components (1-based theta indices), space-separated in one argument
#   TITLE       figure title (plain text)
if (ARGC < 4) {
  print "usage: gnuplot -c convergence.gp CSV PNG \"J1 J2 ...\" TITLE"
  exit status 2
}
csv = ARG1
png = ARG2
components = ARG3
title_text = ARG4

set terminal pngcairo size 1100,1200 noenhanced font "sans,10"
set output png
set datafile separator comma
set datafile columnheaders
set grid
set key outside right top vertical Left reverse
set lmargin 12
set rmargin 24

set multiplot layout 4,1 title title_text

set format x ""
set logscale y
set format y "%.0e"
set ylabel "J [A^2 s]"
plot csv using "k":"J" with lines linecolor rgb "#1f77b4" title "J"

set ylabel "NRMSE_z [1]"
plot csv using "k":"nrmse_z" with lines linecolor rgb "#2ca02c" title "NRMSE_z"

unset logscale y
set format y "%g"
set ylabel "v_c [m/s]"
plot csv using "k":"v_c" with lines linecolor rgb "#d62728" title "v_c (largest)", \
     csv using "k":"v_c_first" with lines dashtype 2 linecolor rgb "gray40" title "v_c,first"

set ylabel "theta-hat_j / theta_j,true"
set xlabel "operation k"
set format x "%g"
plot for [j in components] csv using "k":(column("theta_over_true_".j)) with lines linewidth 1.2 title "j = ".j, \
     1 with lines dashtype 3 linecolor rgb "black" notitle

unset multiplot
unset output
