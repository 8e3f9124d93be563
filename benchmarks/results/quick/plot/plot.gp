# gnuplot script written by tsobs_bench: gnuplot plot.gp (in this directory)
set terminal pngcairo size 960,640 font ',11'
set termoption noenhanced
set logscale xy
set grid
set key left top
set format x '%g'
set xlabel 'rules r'
set output '../time_vs_rules.png'
set ylabel 'time [s], end to end (model in -> verified gains out)'
set title 'lipschitz max-beta, synthetic family n = 6, p_out = 2, median of 1 runs; filled = optimal, open = not optimal'
plot 'ipopt.dat' using 1:2 with linespoints lw 2 pt 7 lc 1 title 'ipopt', 'nlopt.dat' using 1:2 with linespoints lw 2 pt 7 lc 2 title 'nlopt', 'barrier.dat' using 1:2 with linespoints lw 2 pt 7 lc 3 title 'barrier', 'barrier-1t.dat' using 1:2 with linespoints lw 2 pt 7 lc 4 title 'barrier-1t', 'cli.dat' using 1:2 with linespoints lw 2 pt 7 lc 5 title 'cli', 'sdpa.dat' using 1:2 with linespoints lw 2 pt 7 lc 6 title 'sdpa', 'dsdp.dat' using 1:2 with linespoints lw 2 pt 7 lc 7 title 'dsdp', 'dsdp-not-optimal.dat' using 1:2 with points pt 6 ps 1.5 lc 7 notitle, 'csdp.dat' using 1:2 with linespoints lw 2 pt 7 lc 8 title 'csdp'
set output '../solve_vs_rules.png'
set ylabel 'time [s], solve only'
set title 'lipschitz max-beta, synthetic family n = 6, p_out = 2, median of 1 runs; filled = optimal, open = not optimal'
plot 'ipopt.dat' using 1:3 with linespoints lw 2 pt 7 lc 1 title 'ipopt', 'nlopt.dat' using 1:3 with linespoints lw 2 pt 7 lc 2 title 'nlopt', 'barrier.dat' using 1:3 with linespoints lw 2 pt 7 lc 3 title 'barrier', 'barrier-1t.dat' using 1:3 with linespoints lw 2 pt 7 lc 4 title 'barrier-1t', 'cli.dat' using 1:3 with linespoints lw 2 pt 7 lc 5 title 'cli', 'sdpa.dat' using 1:3 with linespoints lw 2 pt 7 lc 6 title 'sdpa', 'dsdp.dat' using 1:3 with linespoints lw 2 pt 7 lc 7 title 'dsdp', 'dsdp-not-optimal.dat' using 1:3 with points pt 6 ps 1.5 lc 7 notitle, 'csdp.dat' using 1:3 with linespoints lw 2 pt 7 lc 8 title 'csdp'
