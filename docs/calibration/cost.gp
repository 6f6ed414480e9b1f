# docs/calibration/cost.gp: the cost against iterations, both of Appendix A's costs from
# the same guesses (gnuplot docs/calibration/cost.gp, from the project's root).
set terminal pngcairo size 760,420 font ",10"
set output "docs/calibration/cost.png"
set datafile separator ","
set logscale y
set format y "10^{%L}"
set xlabel "Levenberg-Marquardt iteration"
set ylabel "cost / cost of the guesses"
set title "Calibration from guesses off by 5 cm, 5°, 10 % focal, 1 cm (seed 1, 40 poses)"
set key top right
set grid
stats "docs/calibration/cost-seed1.csv" using 2 every ::1::1 nooutput name "I"
stats "docs/calibration/cost-seed1.csv" using 3 every ::1::1 nooutput name "W"
plot "docs/calibration/cost-seed1.csv" every ::1 using 1:($2/I_min) with linespoints lw 2 title "image space: Σ‖c − p∘g(q)‖² (the paper's)", \
     "" every ::1 using 1:($3/W_min) with linespoints lw 2 title "workspace: Σ‖p†(c) − g(q)‖² (Hollerbach's)"
