"""The assessment: handling-quality criteria, the thesis's campaigns, grading, figures and the report
(report), and the thesis's claims beside ours (claims)."""
