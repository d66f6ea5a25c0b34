"""leeway eval campaigns on a cluster: `leeway-eval-ray` (docs/campaigns.md)."""
