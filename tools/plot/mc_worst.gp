# Figure (d) of the Monte Carlo (case study §9): z(t) against z_ref(t) at the last operation of each strategy's
# worst devices, one panel per strategy, read from DATA_DIR/<label>/worst.csv (columns criterion, device, value,
# t, z_ref, z: one block of rows per criterion; SI units). The legend sits below each panel.
#
# Usage: gnuplot -c mc_worst.gp OUT TERM DATA_DIR LABELS ZRANGE TITLE CURVES
#   ZRANGE  "Z_MIN Z_MAX": the stops, m
#   CURVES  the curves to draw, three words each: LABEL CRITERION "LEGEND" (the rows of LABEL's worst.csv whose
#           criterion is CRITERION). A device that is the worst by two criteria is one curve, not two.
if (ARGC < 7) {
  print "usage: gnuplot -c mc_worst.gp OUT TERM DATA_DIR LABELS ZRANGE TITLE CURVES"
  exit status 2
}
out = ARG1
dir = ARG3
labels = ARG4
zmin_mm = real(word(ARG5, 1)) * 1e3
zmax_mm = real(word(ARG5, 2)) * 1e3
curves = ARG7
n = words(labels)
nc = words(curves) / 3
height = 120 + 300 * n

if (ARG2 eq "svg") {
  set terminal svg size 800,height noenhanced font "sans,11" background rgb "white"
} else {
  set terminal pngcairo size 800,height noenhanced font "sans,9" background rgb "white"
}
set output out
set datafile separator comma
set datafile columnheaders
set grid
set key outside below center vertical
set ylabel "z [mm]"
pad = 0.05 * (zmax_mm - zmin_mm)
set yrange [zmin_mm - pad : zmax_mm + pad]
file(i) = dir . "/" . word(labels, i) . "/worst.csv"
palette = "#d62728 #1f77b4 #2ca02c #9467bd"

set multiplot layout n,1 title ARG6
do for [i=1:n] {
  label = word(labels, i)
  set title label . ": last operation"
  if (i == n) { set xlabel "t [ms]" } else { unset xlabel }
  # z_ref from the rows of the panel's first curve, then each curve of this label.
  cmd = ""
  m = 0
  do for [c=1:nc] {
    if (word(curves, 3 * c - 2) eq label) {
      m = m + 1
      crit = word(curves, 3 * c - 1)
      if (m == 1) {
        cmd = sprintf("plot file(%d) using ($4*1e3):(strcol(1) eq '%s' ? $5*1e3 : NaN) with lines dashtype 2 " . \
                      "linewidth 2 linecolor rgb 'black' title 'z_ref'", i, crit)
      }
      cmd = cmd . sprintf(", file(%d) using ($4*1e3):(strcol(1) eq '%s' ? $6*1e3 : NaN) with lines linewidth 1.5 " . \
                          "linecolor rgb '%s' title '%s'", i, crit, word(palette, m), word(curves, 3 * c))
    }
  }
  if (m > 0) { eval cmd }
}
unset multiplot
unset output
