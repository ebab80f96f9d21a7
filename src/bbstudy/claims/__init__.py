"""The paper's claims: declared specs (``specs``), one rule engine (``rules``), the claims
table (``evaluate``), its Markdown (``verdicts``), what-if checks and findings."""
