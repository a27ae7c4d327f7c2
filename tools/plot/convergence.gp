# The convergence of `r2r-sim run` against the operation k, one or several strategies on the same device:
#   J (log); NRMSE_z (log); v_c: one line per strategy on shared axes;
#   then theta-hat_j / theta_j,true of every adapted j: one panel per strategy (same y range), one line per j.
# Reads operations.csv files (one header line; columns are found by name, so added columns do not break it; an
# empty field, e.g. v_c without an impact, is a missing value). The legend sits right of the data.
#
# Usage: gnuplot -c convergence.gp PNG "J1 J2 ..." TITLE CSVS LABELS
#   PNG         output path
#   J1 J2 ...   the adapted components (1-based theta indices), space-separated in one argument
#   TITLE       figure title (plain text)
#   CSVS        the operations.csv paths, space-separated, each in double quotes
#   LABELS      one label per CSV (strategy ids: no spaces), space-separated
if (ARGC < 5) {
  print "usage: gnuplot -c convergence.gp PNG \"J1 J2 ...\" TITLE CSVS LABELS"
  exit status 2
}
png = ARG1
components = ARG2
title_text = ARG3
csvs = ARG4
labels = ARG5
n = words(labels)
csv(i) = word(csvs, i)
palette = "#1f77b4 #d62728 #2ca02c #9467bd #ff7f0e #8c564b #17becf #7f7f7f"
color(i) = word(palette, (i - 1) % 8 + 1)

panels = 3 + n
set terminal pngcairo size 1100,(300 * panels + 100) noenhanced font "sans,10"
set output png
set datafile separator comma
set datafile columnheaders
set grid
set key outside right top vertical Left reverse
set lmargin 12
set rmargin 30
set xrange [1:*]
set autoscale xfixmax

# The common y range of every theta panel, so that the strategies compare at a glance.
tlo = 1.0
thi = 1.0
do for [i=1:n] {
  do for [j in components] {
    stats csv(i) using (column("theta_over_true_".j)) nooutput
    tlo = STATS_min < tlo ? STATS_min : tlo
    thi = STATS_max > thi ? STATS_max : thi
  }
}
tpad = (thi - tlo) > 0 ? 0.05 * (thi - tlo) : 0.01

set multiplot layout panels,1 title title_text

set format x ""
set logscale y
set format y "%.0e"
set ylabel "J [A^2 s]"
plot for [i=1:n] csv(i) using "k":"J" with lines linecolor rgb color(i) title word(labels, i)

set ylabel "NRMSE_z [1]"
plot for [i=1:n] csv(i) using "k":"nrmse_z" with lines linecolor rgb color(i) title word(labels, i)

unset logscale y
set format y "%g"
set ylabel "v_c [m/s]"
if (n == 1) {
  plot csv(1) using "k":"v_c" with lines linecolor rgb color(1) title "v_c (largest)", \
       csv(1) using "k":"v_c_first" with lines dashtype 2 linecolor rgb "gray40" title "v_c,first"
} else {
  plot for [i=1:n] csv(i) using "k":"v_c" with lines linecolor rgb color(i) title word(labels, i) . " (largest)"
}

set yrange [tlo - tpad : thi + tpad]
do for [i=1:n] {
  set ylabel "theta-hat_j / theta_j,true"
  if (n > 1) { set title word(labels, i) offset 0,-0.5 } else { unset title }
  if (i == n) { set xlabel "operation k"; set format x "%g" }
  plot for [j in components] csv(i) using "k":(column("theta_over_true_".j)) with lines linewidth 1.2 title "j = ".j, \
       1 with lines dashtype 3 linecolor rgb "black" title "true value"
}

unset multiplot
unset output
