# Figure (d) of the Monte Carlo (case study §9): z(t) against z_ref(t) at the last operation of each strategy's
# worst devices, one panel per strategy, read from DATA_DIR/<label>/worst.csv (columns t, z_ref, then one z
# column per worst device, its header naming the device and why it is the worst; SI units).
#
# Usage: gnuplot -c mc_worst.gp OUT TERM DATA_DIR LABELS ZRANGE TITLE
#   ZRANGE  "Z_MIN Z_MAX": the stops, m
if (ARGC < 6) {
  print "usage: gnuplot -c mc_worst.gp OUT TERM DATA_DIR LABELS ZRANGE TITLE"
  exit status 2
}
out = ARG1
dir = ARG3
labels = ARG4
zmin_mm = real(word(ARG5, 1)) * 1e3
zmax_mm = real(word(ARG5, 2)) * 1e3
n = words(labels)
height = 120 + 260 * n

if (ARG2 eq "svg") {
  set terminal svg size 800,height noenhanced font "sans,11" background rgb "white"
} else {
  set terminal pngcairo size 800,height noenhanced font "sans,9" background rgb "white"
}
set output out
set datafile separator comma
set grid
set key bottom left opaque box
set ylabel "z [mm]"
pad = 0.05 * (zmax_mm - zmin_mm)
set yrange [zmin_mm - pad : zmax_mm + pad]
file(i) = dir . "/" . word(labels, i) . "/worst.csv"

set multiplot layout n,1 title ARG6
do for [i=1:n] {
  set title word(labels, i) . ": last operation"
  if (i == n) { set xlabel "t [ms]" } else { unset xlabel }
  plot file(i) using ($1*1e3):($2*1e3) with lines dashtype 2 linewidth 2 linecolor rgb "black" title "z_ref", \
       for [c=3:4] file(i) using ($1*1e3):(column(c)*1e3) with lines linewidth 1.5 title columnhead(c)
}
unset multiplot
unset output
