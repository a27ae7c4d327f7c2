# One operation of r2r-sim as three stacked panels over t in ms:
#   voltage u (V); current i and predicted current i_pred (A); position z and z_ref (mm) with the stops.
# Reads the CSV written by r2r-sim (columns t,u,i,i_pred,z,z_ref,v in SI units, one header line; an empty
# i_pred field is a missing value).
#
# Usage: gnuplot -c operation.gp CSV PNG Z_MIN Z_MAX HAS_PRED T_REF TITLE
#   CSV, PNG   input and output paths
#   Z_MIN/MAX  the stops, m
#   HAS_PRED   1: plot i_pred, 0: no prediction (uncontrolled activation)
#   T_REF      reference landing time t_p + T, s (dashed vertical line, labelled in every panel's legend)
#   TITLE      figure title (plain text)
if (ARGC < 7) {
  print "usage: gnuplot -c operation.gp CSV PNG Z_MIN Z_MAX HAS_PRED T_REF TITLE"
  exit status 2
}
csv = ARG1
png = ARG2
zmin_mm = real(ARG3) * 1e3
zmax_mm = real(ARG4) * 1e3
has_pred = int(ARG5)
tref_ms = real(ARG6) * 1e3
title_text = ARG7

set terminal pngcairo size 1100,1000 noenhanced font "sans,10"
set output png
set datafile separator comma
set datafile missing NaN
set grid
set key outside right top vertical Left reverse
set lmargin 11
set rmargin 34
set arrow 1 from first tref_ms, graph 0 to first tref_ms, graph 1 nohead dashtype 2 linecolor rgb "gray50"
set label 1 sprintf(" t_ref = %.4g ms", tref_ms) at first tref_ms, graph 0.5 left textcolor rgb "gray30" front
# The legend entry of the vertical line (an empty curve in its style).
tref_key = "t_ref (reference landing)"

set multiplot layout 3,1 title title_text

# A constant voltage (uncontrolled activation) would give gnuplot an empty autoscaled range: pad it explicitly.
stats csv skip 1 using 2 nooutput
u_pad = (STATS_max - STATS_min) > 0 ? 0.05 * (STATS_max - STATS_min) : 1
set yrange [STATS_min - u_pad : STATS_max + u_pad]
set ylabel "u [V]"
set format x ""
plot csv skip 1 using ($1*1e3):2 with steps linecolor rgb "#1f77b4" title "u (held)", \
     NaN with lines dashtype 2 linecolor rgb "gray50" title tref_key

set ylabel "i [A]"
set autoscale y
set offsets 0, 0, graph 0.05, graph 0.05
if (has_pred) {
  plot csv skip 1 using ($1*1e3):3 with lines linecolor rgb "#d62728" title "i (sampled)", \
       csv skip 1 using ($1*1e3):4 with lines dashtype 2 linewidth 1.5 linecolor rgb "black" title "i_pred", \
       NaN with lines dashtype 2 linecolor rgb "gray50" title tref_key
} else {
  plot csv skip 1 using ($1*1e3):3 with lines linecolor rgb "#d62728" title "i (sampled)", \
       NaN with lines dashtype 2 linecolor rgb "gray50" title tref_key
}

set ylabel "z [mm]"
set offsets 0, 0, 0, 0
set xlabel "t [ms]"
set format x "%g"
set yrange [zmin_mm - 0.05*(zmax_mm - zmin_mm) : zmax_mm + 0.05*(zmax_mm - zmin_mm)]
plot csv skip 1 using ($1*1e3):($5*1e3) with lines linewidth 1.5 linecolor rgb "#2ca02c" title "z", \
     csv skip 1 using ($1*1e3):($6*1e3) with lines dashtype 2 linecolor rgb "black" title "z_ref", \
     zmin_mm with lines dashtype 3 linecolor rgb "gray30" title "stops", \
     zmax_mm with lines dashtype 3 linecolor rgb "gray30" notitle, \
     NaN with lines dashtype 2 linecolor rgb "gray50" title tref_key

unset multiplot
unset output
