# Written by `pcso eval --sweep`; regenerate the images with `gnuplot eval-lsys_tree.gp` in this directory.
mc = "eval-lsys_tree-mc.dat"
imp = "eval-lsys_tree-impostor.dat"
set logscale xy
set grid xtics ytics mxtics mytics lc rgb '#dddddd'
set xlabel 'time per query (ns, one core)'
set ylabel 'RMSE of visibility'
set key outside right top box
set format y '%g'
set title "lsys_tree.obj: far field, p2c + c2c (400 queries)" noenhanced
set style line 1 lc rgb '#333333' lw 2 pt 7 ps 0.8
set terminal pngcairo size 1200,800 font ',11'
set output "eval-lsys_tree.png"
plot mc using 1:2 with linespoints ls 1 title 'Monte Carlo, N rays', \
     mc using 1:2:3 with labels offset 0.6,0.6 font ',8' notitle, \
     imp index 0 using 1:2 with points pt 5 ps 1.0 lc rgb '#1f77b4' title "candidate defaults" noenhanced, \
     imp index 0 using 1:2:3 with labels offset 0,-0.7 font ',7' tc rgb '#1f77b4' noenhanced notitle, \
     imp index 1 using 1:2 with points pt 9 ps 1.0 lc rgb '#d62728' title "planes x resolution" noenhanced, \
     imp index 1 using 1:2:3 with labels offset 0,-0.7 font ',7' tc rgb '#d62728' noenhanced notitle, \
     imp index 2 using 1:2 with points pt 13 ps 1.0 lc rgb '#2ca02c' title "encodings at 144x64" noenhanced, \
     imp index 3 using 1:2 with points pt 11 ps 1.0 lc rgb '#9467bd' title "threshold at P x 64" noenhanced, \
     imp index 4 using 1:2 with points pt 7 ps 1.0 lc rgb '#ff7f0e' title "planes x resolution, auto threshold" noenhanced, \
     imp index 5 using 1:2 with points pt 15 ps 1.0 lc rgb '#8c564b' title "level rule / sigma / weights at 16x256" noenhanced, \
     imp index 6 using 1:2 with points pt 3 ps 1.0 lc rgb '#e377c2' title "level rule / sigma / weights at 144x64" noenhanced, \
     imp index 7 using 1:2 with points pt 1 ps 1.0 lc rgb '#17becf' title "fallback at 144x64 t0.995" noenhanced, \
     imp index 8 using 1:2 with points pt 6 ps 2.2 lc rgb '#000000' title "evaluated impostor (144x64)" noenhanced
set terminal svg size 1200,800 dynamic font ',11'
set output "eval-lsys_tree.svg"
replot
unset output
