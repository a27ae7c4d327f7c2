# A bundle of the robustness sweep (case study §11: the realistic bundle) with the strategies side by side: per
# strategy and operation read, the median and p10-p90 of v_c/v_c,30V (left) and of NRMSE_z (right) on the
# bundle's plant, and beside it (grey) on the plant of §2, the baseline. Read from DATA (columns series,
# v_c_rel_p10/p50/p90, nrmse_z_p10/p50/p90, the same prefixed base_; "inf" where more than the band's share of
# devices had no value).
#
# Usage: gnuplot -c robustness_bundle.gp OUT TERM DATA TITLE VC NRMSE BUNDLE_TITLE HAS_BASE ROWS
#   VC, NRMSE  "MIN MAX" of the two logarithmic y axes; values beyond are drawn at the edge
#   HAS_BASE   1 when the plan has the baseline, else 0
#   ROWS       the number of series (rows of DATA)
if (ARGC < 9) {
  print "usage: gnuplot -c robustness_bundle.gp OUT TERM DATA TITLE VC NRMSE BUNDLE_TITLE HAS_BASE ROWS"
  exit status 2
}
out = ARG1
data = ARG3
has_base = int(ARG8)
rows = int(ARG9)
width = 300 + 2 * 70 * rows

if (ARG2 eq "svg") {
  set terminal svg size width,560 noenhanced font "sans,11" background rgb "white"
} else {
  set terminal pngcairo size width,560 noenhanced font "sans,9" background rgb "white"
}
set output out
set datafile separator comma
set datafile columnheaders
set grid ytics
set logscale y
set format y "%.0e"
set xrange [-0.6:rows - 0.4]
set xtics rotate by -40 left
set bmargin 9
set key outside below center horizontal
lo = 0.0
hi = 1.0
clip(x) = (x != x) ? x : (x > hi ? hi : (x < lo ? lo : x))
v(name) = clip(column(name))

set multiplot layout 1,2 title ARG4 . "\nmedian (point) and p10-p90 (bar) at each strategy's reads"
do for [panel=1:2] {
  q = (panel == 1) ? "v_c_rel" : "nrmse_z"
  range = (panel == 1) ? ARG5 : ARG6
  lo = real(word(range, 1))
  hi = real(word(range, 2))
  set yrange [lo:hi]
  set ylabel (panel == 1 ? "v_c / v_c,30V [1]" : "NRMSE_z [1]")
  plot data using ($0 - 0.12):(v(q."_p50")):(v(q."_p10")):(v(q."_p90")):xtic(1) with yerrorbars \
           pointtype 7 pointsize 1 linewidth 1.5 linecolor rgb "#d62728" title ARG7, \
       for [b in (has_base ? "base_" : "")] data using ($0 + 0.12):(v(b.q."_p50")):(v(b.q."_p10")):(v(b.q."_p90")) \
           with yerrorbars pointtype 6 pointsize 1 linewidth 1.5 linecolor rgb "#7f7f7f" \
           title "baseline (the plant of section 2)"
}
unset multiplot
unset output
