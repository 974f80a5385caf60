# gnuplot script written by mhslide; run `gnuplot <this file>` in this folder.
set terminal pngcairo size 1100,720 enhanced font 'Sans,11'
set output "e-slope-profiles.png"
set datafile separator ','
set key autotitle columnhead
set grid
set key outside right top
set title "(e) demo slope: surface y_s (top of the disks, bins of 2 d_{50}) at the end of each run"
set xlabel "x [m, prototype]"
set ylabel "y_s [m, prototype, above the base]"
set key below box
plot "e-slope-profiles.csv" using 1:2 with lines lw 3 lc rgb 'black' title "initial (seed 1)", \
     "e-slope-profiles.csv" using 1:3 with lines lw 1.5 title "coarse (0.4, 29 x 14)", \
     "e-slope-profiles.csv" using 1:4 with lines lw 1.5 title "default (0.2, 58 x 27)", \
     "e-slope-profiles.csv" using 1:5 with lines lw 1.5 title "fine (0.1, 87 x 41)", \
     "e-slope-profiles.csv" using 1:6 with lines lw 2.5 lc rgb 'red' title "reference (0.05, 116 x 54)", \
     "e-slope-profiles.csv" using 1:7 with lines lw 1.2 dt 2 title "default, seed 2 (0.2, 58 x 27)", \
     "e-slope-profiles.csv" using 1:8 with lines lw 1.2 dt 2 title "default, seed 3 (0.2, 58 x 27)"
reset
set datafile separator ','
set key autotitle columnhead
