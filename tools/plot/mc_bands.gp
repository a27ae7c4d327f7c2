# One Monte Carlo quantity against the operation k for several strategies (case study §9, figures (a)-(c)):
# per strategy the median line, the p25-p75 band and the p10-p90 band (lighter), read from
# DATA_DIR/<label>/percentiles.csv (columns k, <column>_p10 ... <column>_p90; "inf" where NaN ranked last).
# One or two strategies share one set of axes, the legend below the data; three or more get one panel each
# (small multiples on the same axes: overlaid translucent bands would blend into an unreadable colour).
#
# Usage: gnuplot -c mc_bands.gp OUT TERM DATA_DIR LABELS SPEC HLINE YLABEL TITLE HLINE_TITLE
#   OUT          output file
#   TERM         png | svg
#   DATA_DIR     directory holding one subdirectory per label
#   LABELS       space-separated strategy labels (portable names: no spaces, no quotes)
#   SPEC         "COLUMN SCALE LOG YMIN YMAX": the column base name, a factor applied to every value (1e3: s to
#                ms), 1 for a logarithmic y axis, and the y range; values beyond it (+inf: more than 10 % or 25 %
#                of the devices without a value) are drawn at its edge
#   HLINE        a horizontal reference line at this y (already scaled), or "none"
#   YLABEL, TITLE, HLINE_TITLE   plain text
if (ARGC < 9) {
  print "usage: gnuplot -c mc_bands.gp OUT TERM DATA_DIR LABELS SPEC HLINE YLABEL TITLE HLINE_TITLE"
  exit status 2
}
out = ARG1
dir = ARG3
labels = ARG4
col = word(ARG5, 1)
scale = real(word(ARG5, 2))
logy = int(word(ARG5, 3))
ymin = real(word(ARG5, 4))
ymax = real(word(ARG5, 5))
has_h = (ARG6 ne "none")
hv = has_h ? real(ARG6) : 0.0
n = words(labels)
multiples = (n >= 3)
cols = multiples ? (n <= 4 ? 2 : 3) : 1
rows = multiples ? (n + cols - 1) / cols : 1
width = multiples ? 450 * cols : 800
height = multiples ? 80 + 300 * rows : 540

if (ARG2 eq "svg") {
  set terminal svg size width,height noenhanced font "sans,11" background rgb "white"
} else {
  set terminal pngcairo size width,height noenhanced font "sans,9" background rgb "white"
}
set output out
set datafile separator comma
set grid
set ylabel ARG7
if (logy) { set logscale y; set format y "%.0e" }
set yrange [ymin:ymax]
set xrange [1:*]

clip(x) = (x != x) ? x : (x > ymax ? ymax : (x < ymin ? ymin : x))
v(name) = clip(column(name) * scale)
palette = "#1f77b4 #d62728 #2ca02c #9467bd #ff7f0e #8c564b #17becf #7f7f7f"
color(i) = word(palette, (i - 1) % 8 + 1)
file(i) = dir . "/" . word(labels, i) . "/percentiles.csv"

if (!multiples) {
  set title ARG8
  set xlabel "operation k"
  set key outside below center horizontal
  plot for [i=1:n] file(i) using "k":(v(col."_p10")):(v(col."_p90")) with filledcurves \
           fillcolor rgb color(i) fillstyle transparent solid 0.12 noborder notitle, \
       for [i=1:n] file(i) using "k":(v(col."_p25")):(v(col."_p75")) with filledcurves \
           fillcolor rgb color(i) fillstyle transparent solid 0.30 noborder notitle, \
       for [i=1:n] file(i) using "k":(v(col."_p50")) with lines linewidth 2 linecolor rgb color(i) \
           title word(labels, i) . " median (p25-p75, p10-p90 shaded)", \
       (has_h ? hv : NaN) with lines dashtype 2 linewidth 1.5 linecolor rgb "black" title (has_h ? ARG9 : "")
} else {
  set key off
  note = "median (line), p25-p75 and p10-p90 (shaded)" . (has_h ? "; dashed: " . ARG9 : "")
  set multiplot layout rows,cols title ARG8 . "\n" . note
  do for [i=1:n] {
    set title word(labels, i)
    if (i > n - cols) { set xlabel "operation k" } else { unset xlabel }
    plot file(i) using "k":(v(col."_p10")):(v(col."_p90")) with filledcurves \
             fillcolor rgb color(i) fillstyle transparent solid 0.15 noborder, \
         file(i) using "k":(v(col."_p25")):(v(col."_p75")) with filledcurves \
             fillcolor rgb color(i) fillstyle transparent solid 0.35 noborder, \
         file(i) using "k":(v(col."_p50")) with lines linewidth 2 linecolor rgb color(i), \
         (has_h ? hv : NaN) with lines dashtype 2 linewidth 1.5 linecolor rgb "black"
  }
  unset multiplot
}
unset output
