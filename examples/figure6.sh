#!/usr/bin/env bash
# dtsim: Figure 6 of Kahraman (2001), "A spline joint formulation for drive
# train torsional dynamic models", J. Sound Vib. 241(2), 345-361.
#
# The dimensionless displacement function G(x) of a spline joint with n = 5
# teeth, backlash 2a and the linear spacing-error pattern alpha_i = (i-1)*0.5:
#   exact, eq. (9b):  G(x) = sum_i [max(0, x-1-alpha_i) - max(0, -x-1-alpha'_i)],
#                     alpha'_i = max_j alpha_j - alpha_i;
#   approximate, eq. (13) (from eq. 10-12, H(x') = (x'/alpha + 1/2)/n):
#                     G = (x-1)^2/(2 alpha) + (x-1)/2 for 1 <= x < (n-1)alpha + 1,
#                     G = n(x-1) - n(n+1)alpha/2 + n alpha beyond, odd in x.
# Both agree for |x| < 1 and |x| >= 3; in between they differ by at most
# alpha/8 = 0.0625 (at the middle of each segment).
#
# usage: examples/figure6.sh DTSIM OUTDIR
#   writes OUTDIR/figure6.csv (x,G_exact,G_approx) and OUTDIR/figure6.png
set -euo pipefail

if [ $# -ne 2 ]; then
  echo "usage: $0 DTSIM OUTDIR" >&2
  exit 2
fi
dtsim=$1
out=$2
mkdir -p "$out"

"$dtsim" g --teeth 5 --alpha 0.5 --from -4 --to 4 --step 0.01 \
  --plot "$out/figure6.png" > "$out/figure6.csv"

# the table: a header and 801 rows; the plot: a non-empty PNG
if [ "$(head -n 1 "$out/figure6.csv")" != "x,G_exact,G_approx" ]; then
  echo "$0: $out/figure6.csv has no x,G_exact,G_approx header" >&2
  exit 1
fi
rows=$(($(wc -l < "$out/figure6.csv") - 1))
if [ "$rows" -ne 801 ]; then
  echo "$0: $out/figure6.csv has $rows rows, expected 801" >&2
  exit 1
fi
if [ ! -s "$out/figure6.png" ] || \
   [ "$(head -c 4 "$out/figure6.png" | od -An -tx1 | tr -d ' \n')" != "89504e47" ]; then
  echo "$0: $out/figure6.png is missing or not a PNG" >&2
  exit 1
fi
echo "figure 6: $out/figure6.csv ($rows rows), $out/figure6.png"
