"""Rule body: print the regression table and fail naming every threshold beyond its tolerance."""

import sys

from lce_core.analysis.regression import check_regression

sys.exit(check_regression(snakemake.input[0], snakemake.log[0]))
