# gnuplot script written by mhslide; run `gnuplot <this file>` in this folder.
set terminal pngcairo size 1100,760 enhanced font 'Sans,11'
set output "e-slope.png"
set datafile separator ','
set key autotitle columnhead
set grid
set key outside right top
set title "(e) demo slope: final surface and runout error against the reference, vs wall time"
set xlabel "wall time of shake-couple [s] (2 thread(s))"
set ylabel "error against the reference"
set logscale xy
set format x '10^{%L}'
set format y '10^{%L}'
set key below box
set offsets graph 0.05, graph 0.05, graph 0.1, graph 0.1
set label 1 'time\_step\_factor beside each point' at graph 0.02, graph 0.04 left font ',9'
set object 1 rect from graph 0, graph 0 to graph 1, first 0.026727 fc rgb '#1f77b4' fs transparent solid 0.10 noborder behind
set object 2 rect from graph 0, graph 0 to graph 1, first 3 fc rgb '#ff7f0e' fs transparent solid 0.10 noborder behind
plot "e-slope-resolutions.csv" using 2:3 with linespoints lw 2 pt 7 ps 1.3 lc rgb '#1f77b4' title "profile: RMS(y_s - y_{s,ref})/H", \
     "e-slope-resolutions.csv" using 2:4 with linespoints lw 2 pt 5 ps 1.3 dt 2 lc rgb '#ff7f0e' title "runout: |R - R_{ref}|/R_{ref}", \
     "e-slope-resolutions.csv" using 2:3:(sprintf('%g', $1)) with labels offset 1.5,0.9 font ',9' title "", \
     "e-slope-seeds.csv" using 2:3 with points pt 6 ps 1.6 lw 2 lc rgb '#1f77b4' title "profile, seeds 2, 3 (default) against the seed-1 reference", \
     "e-slope-seeds.csv" using 2:4 with points pt 4 ps 1.6 lw 2 lc rgb '#ff7f0e' title "runout, seeds 2, 3 against the seed-1 reference", \
     "e-slope-spread.csv" using 1:2 with lines lw 2 lc rgb '#1f77b4' title "profile seed spread (RMS from the seeds' mean)/H", \
     "e-slope-spread.csv" using 1:3 with lines lw 1.5 dt 3 lc rgb '#1f77b4' title "profile seed spread, pairwise RMS/H (noise of a two-run difference)", \
     "e-slope-spread.csv" using 1:4 with lines lw 2 lc rgb '#ff7f0e' title "runout seed spread (max - min)/mean", \
     "e-slope-default.csv" using 2:3 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title "default setting (0.2, the demo's grid)", \
     "e-slope-default.csv" using 2:4 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title ""
reset
set datafile separator ','
set key autotitle columnhead
