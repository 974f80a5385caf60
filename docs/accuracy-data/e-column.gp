# gnuplot script written by mhslide; run `gnuplot <this file>` in this folder.
set terminal pngcairo size 1000,620 enhanced font 'Sans,11'
set output "e-column.png"
set datafile separator ','
set key autotitle columnhead
set grid
set key outside right top
set title "(e) granular column collapse, 0.05 s at 50 g: runout error against wall time"
set xlabel "wall time [s] (one thread)"
set ylabel "error"
set logscale xy
set format x '10^{%L}'
set format y '10^{%L}'
set key inside bottom left box opaque
set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05
set label 1 'time step factor beside each point' at graph 0.98, graph 0.95 right
plot "e-column.csv" using 2:3 with linespoints lw 2 pt 7 ps 1.2 title "runout error", \
     "e-column.csv" using 2:3:(sprintf('%g', $1)) with labels offset 1.2,0.8 font ',9' title "", \
     "e-column-default.csv" using 2:3 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title "default setting", \
     "e-column.csv" using 2:4 with linespoints lw 2 pt 5 ps 1.2 dt 2 title "seed spread", \
     "e-column-default.csv" using 2:4 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title ""
reset
set datafile separator ','
set key autotitle columnhead
