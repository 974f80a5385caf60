# gnuplot script written by mhslide; run `gnuplot <this file>` in this folder.
set terminal pngcairo size 1000,620 enhanced font 'Sans,11'
set output "a-collision.png"
set datafile separator ','
set key autotitle columnhead
set grid
set key outside right top
set title "(a) binary collision: restitution error against wall time"
set xlabel "wall time [s] (one thread)"
set ylabel "error"
set logscale xy
set format x '10^{%L}'
set format y '10^{%L}'
set key inside bottom left box opaque
set offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05
set label 1 'time step factor beside each point' at graph 0.98, graph 0.95 right
plot "a-collision.csv" using 2:3 with linespoints lw 2 pt 7 ps 1.2 title "dashpot centred", \
     "a-collision.csv" using 2:3:(sprintf('%g', $1)) with labels offset 1.2,0.8 font ',9' title "", \
     "a-collision-default.csv" using 2:3 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title "default setting", \
     "a-collision.csv" using 2:4 with linespoints lw 2 pt 5 ps 1.2 dt 2 title "dashpot worst phase", \
     "a-collision-default.csv" using 2:4 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title "", \
     "a-collision.csv" using 2:5 with linespoints lw 2 pt 9 ps 1.4 dt 3 title "table1 law", \
     "a-collision-default.csv" using 2:5 with points pt 6 ps 3.5 lw 3 lc rgb 'red' title ""
reset
set datafile separator ','
set key autotitle columnhead
