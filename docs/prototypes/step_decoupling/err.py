#!/usr/bin/env python3
"""Arming-time errors of study runs against a reference study (same grid, same row order).
Usage: err.py REF/evaluations.csv RUN/evaluations.csv ...: status changes, and over the runs armed
in both the median, 90 % and largest relative difference and the count above 1e-4."""
import csv,sys
def load(p):
    r=list(csv.DictReader(open(p))); return r
ref=load(sys.argv[1]); 
for p in sys.argv[2:]:
    x=load(p); errs=[]; st=0
    for a,b in zip(ref,x):
        if a['status']!=b['status']: st+=1; continue
        if a['status']=='armed':
            ta=float(a['arming_time_s']); tb=float(b['arming_time_s']); errs.append(abs(tb-ta)/ta)
    errs.sort()
    n=len(errs)
    print(p, 'status changes',st,'armed',n,'median %.2e p90 %.2e max %.2e'%(errs[n//2],errs[int(0.9*n)],errs[-1]), 'n>1e-4:',sum(e>1e-4 for e in errs))
