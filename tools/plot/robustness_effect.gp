# One effect of the robustness sweep (case study §11) against its magnitude: per strategy (one column of panels
# each, small multiples: overlaid translucent bands of five strategies would blend) the median of v_c/v_c,30V
# (top) and of NRMSE_z (bottom) at the strategy's K with the p10-p90 band shaded, the median at an earlier read
# dashed (e.g. ceres at k = 30), and the other strategies' medians in grey for comparison. Read from
# DATA_DIR/<label>-k<k>.csv (columns magnitude, v_c_rel_p10/p50/p90, nrmse_z_p10/p50/p90; "inf" where more than
# the band's share of devices had no value).
#
# Usage: gnuplot -c robustness_effect.gp OUT TERM DATA_DIR LABELS MAIN_K EXTRA_K TITLE XLABEL RANGES
#   LABELS   space-separated strategy labels (a-z, 0-9, '_', '-')
#   MAIN_K   space-separated: each strategy's K (its solid line and band)
#   EXTRA_K  space-separated: each strategy's earlier read drawn dashed, or "none"
#   RANGES   "XMIN XMAX VMIN VMAX NMIN NMAX": the magnitude axis, then the two logarithmic y axes (v_c_rel,
#            NRMSE_z); values beyond a y range are drawn at its edge (gnuplot -c passes at most nine arguments)
if (ARGC < 9) {
  print "usage: gnuplot -c robustness_effect.gp OUT TERM DATA_DIR LABELS MAIN_K EXTRA_K TITLE XLABEL RANGES"
  exit status 2
}
out = ARG1
dir = ARG3
labels = ARG4
main_k = ARG5
extra_k = ARG6
n = words(labels)
width = 80 + 300 * n
height = 700

if (ARG2 eq "svg") {
  set terminal svg size width,height noenhanced font "sans,11" background rgb "white"
} else {
  set terminal pngcairo size width,height noenhanced font "sans,9" background rgb "white"
}
set output out
set datafile separator comma
set grid
set key off
set logscale y
set format y "%.0e"
set xrange [real(word(ARG9, 1)):real(word(ARG9, 2))]

palette = "#1f77b4 #d62728 #2ca02c #9467bd #ff7f0e #8c564b #17becf #7f7f7f"
color(i) = word(palette, (i - 1) % 8 + 1)
file(i, k) = dir . "/" . word(labels, i) . "-k" . k . ".csv"
lo = 0.0
hi = 1.0
clip(x) = (x != x) ? x : (x > hi ? hi : (x < lo ? lo : x))
v(name) = clip(column(name))

set multiplot layout 2,n title ARG7 . "\nline: median at the strategy's K; shaded: p10-p90; dashed: median at " . \
    "the earlier read named in the panel; grey: the other strategies' medians"
do for [row=1:2] {
  q = (row == 1) ? "v_c_rel" : "nrmse_z"
  lo = real(word(ARG9, 2 * row + 1))
  hi = real(word(ARG9, 2 * row + 2))
  set yrange [lo:hi]
  do for [i=1:n] {
    k = word(main_k, i)
    e = word(extra_k, i)
    if (row == 1) {
      set title word(labels, i) . " (k = " . k . (e ne "none" ? "; dashed: k = " . e : "") . ")"
    } else {
      unset title
    }
    if (i == 1) { set ylabel (row == 1 ? "v_c / v_c,30V [1]" : "NRMSE_z [1]") } else { unset ylabel }
    if (row == 2) { set xlabel ARG8 } else { unset xlabel }
    others = ""
    do for [j=1:n] { if (j != i) { others = others . sprintf(" %d", j) } }
    extra = (e ne "none") ? e : ""
    # gnuplot evaluates the file names of an empty plot iteration anyway: leave the optional elements out.
    cmd = "plot file(i, k) using 'magnitude':(v(q.'_p10')):(v(q.'_p90')) with filledcurves " . \
          "fillcolor rgb color(i) fillstyle transparent solid 0.2 noborder, "
    if (others ne "") {
      cmd = cmd . "for [w in others] file(int(w), word(main_k, int(w))) using 'magnitude':(v(q.'_p50')) " . \
            "with lines linewidth 1 linecolor rgb '#b0b0b0', "
    }
    if (extra ne "") {
      cmd = cmd . "file(i, extra) using 'magnitude':(v(q.'_p50')) with linespoints dashtype 2 linewidth 1.5 " . \
            "pointtype 6 linecolor rgb color(i), "
    }
    cmd = cmd . "file(i, k) using 'magnitude':(v(q.'_p50')) with linespoints linewidth 2 pointtype 7 " . \
          "pointsize 0.8 linecolor rgb color(i)"
    eval cmd
  }
}
unset multiplot
unset output
