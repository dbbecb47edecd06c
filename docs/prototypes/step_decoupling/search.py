#!/usr/bin/env python3
"""The DOPRI5 tolerance search of commands/bench/bench.cpp (decades 1e-2..1e-10, then four geometric bisections
towards the looser decade; abs_tol = 1e-3 rel_tol) for one prototype variant, per accuracy class.
Usage: search.py LABEL [PROTO_K=.. PROTO_MAXSTEP=..]; the binary is $SADFOR_BIN or build/sadfor."""
import json,subprocess,sys,math,os
bin=os.environ.get('SADFOR_BIN',os.path.join(os.path.dirname(os.path.abspath(__file__)),'../../../build/sadfor'))
_r=subprocess.run([bin,'simulate','--set','model.rel_tol=1e-12','--set','model.abs_tol=1e-15'],capture_output=True,text=True,check=True)
ref=json.loads(_r.stdout)['arming_time_s']  # the bench's reference, default behaviour
def run(env,tol):
    e=dict(os.environ); e.update(env); e['PROTO_STATS']='1'
    p=subprocess.run([bin,'simulate','--set','model.rel_tol=%.17g'%tol,'--set','model.abs_tol=%.17g'%(1e-3*tol)],capture_output=True,text=True,env=e)
    d=json.loads(p.stdout); st=[l for l in p.stderr.splitlines() if l.startswith('PROTO')][0].split()
    return dict(tol=tol,armed=d['status']=='armed',err=(d['arming_time_s']-ref)/ref,rhs=d['rhs_evals'],steps=d['steps'])
def search(env,cls):
    coarser=0;found=False
    for tol in [1e-2,1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9,1e-10]:
        last=run(env,tol)
        if last['armed'] and abs(last['err'])<=cls: found=True;break
        coarser=tol
    if not found: return None
    ok=last;bad=coarser
    if coarser>0:
        for i in range(4):
            mid=run(env,math.sqrt(ok['tol']*bad))
            if mid['armed'] and abs(mid['err'])<=cls: ok=mid
            else: bad=mid['tol']
    return ok
label=sys.argv[1]; env=dict(a.split('=') for a in sys.argv[2:])
for cls in (1e-6,1e-4):
    r=search(env,cls)
    print(label,'class',cls,'tol %.4g err %.3e rhs %d steps %d'%(r['tol'],r['err'],r['rhs'],r['steps']) if r else 'none')
