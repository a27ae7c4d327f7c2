# Figure (e) of the Monte Carlo (case study §9) for one strategy: theta-hat_j / theta_j,true against the
# operation k, one panel per adapted j, median line with the p25-p75 and p10-p90 bands, read from that
# strategy's percentiles.csv (columns theta<j>_ratio_p10 ... _p90). The dashed line at 1 is the true value.
#
# Usage: gnuplot -c mc_theta.gp OUT TERM CSV JS TITLE YRANGE
#   JS      space-separated theta indices, e.g. "1 2 3 4 5 6"
#   YRANGE  "YMIN YMAX"; values beyond are drawn at the edge
if (ARGC < 6) {
  print "usage: gnuplot -c mc_theta.gp OUT TERM CSV JS TITLE YRANGE"
  exit status 2
}
out = ARG1
csv = ARG3
js = ARG4
ymin = real(word(ARG6, 1))
ymax = real(word(ARG6, 2))
n = words(js)
cols = 3
rows = (n + cols - 1) / cols
height = 100 + 280 * rows

if (ARG2 eq "svg") {
  set terminal svg size 900,height noenhanced font "sans,11" background rgb "white"
} else {
  set terminal pngcairo size 900,height noenhanced font "sans,9" background rgb "white"
}
set output out
set datafile separator comma
set grid
set key off
set yrange [ymin:ymax]
set xrange [1:*]
clip(x) = (x != x) ? x : (x > ymax ? ymax : (x < ymin ? ymin : x))
v(name) = clip(column(name))

set multiplot layout rows,cols title ARG5 . "\nmedian (line), p25-p75 and p10-p90 (shaded); dashed: the true value"
do for [i=1:n] {
  j = word(js, i)
  c = "theta" . j . "_ratio"
  set title "theta" . j
  set ylabel "theta-hat_" . j . " / theta_" . j . ",true"
  if (i > n - cols) { set xlabel "operation k" } else { unset xlabel }
  plot csv using "k":(v(c."_p10")):(v(c."_p90")) with filledcurves fillcolor rgb "#1f77b4" \
           fillstyle transparent solid 0.12 noborder, \
       csv using "k":(v(c."_p25")):(v(c."_p75")) with filledcurves fillcolor rgb "#1f77b4" \
           fillstyle transparent solid 0.30 noborder, \
       csv using "k":(v(c."_p50")) with lines linewidth 2 linecolor rgb "#1f77b4", \
       1 with lines dashtype 2 linecolor rgb "black"
}
unset multiplot
unset output
