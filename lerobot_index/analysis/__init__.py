"""Analyses on top of the policy and the envs: evaluation with the funnel record, reports and plots."""
