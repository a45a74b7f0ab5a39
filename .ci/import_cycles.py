#!/usr/bin/env python3
"""No import cycles between the files of src/ (ARCHITECTURE.md): resolves every `crate::` and
`super::` path outside comments and test modules to the file that defines it, and fails when
the file graph has a cycle. Run from the project root: python3 .ci/import_cycles.py"""
import re,os,sys,collections
root='src'
files=[os.path.join(d,f) for d,_,fs in os.walk(root) for f in fs if f.endswith('.rs')]
def modpath(f):
    p=f[len(root)+1:-3].split('/')
    if p[-1]=='mod': p=p[:-1]
    if p==['lib'] or p==['main']: return []
    return p
fmod={f:modpath(f) for f in files}
modfile={tuple(v):k for k,v in fmod.items()}
defs=collections.defaultdict(set)
src={}
for f in files:
    s=open(f).read()
    # strip test modules
    i=s.find('#[cfg(test)]\nmod tests')
    if i>=0: s=s[:i]
    s=re.sub(r"//.*", "", s)
    src[f]=s
    for m in re.finditer(r'^\s*pub(?:\(crate\))?\s+(?:unsafe\s+)?(?:struct|enum|fn|const|type|trait|static|mod)\s+([A-Za-z_0-9]+)',s,re.M):
        defs[f].add(m.group(1))
def resolve(path):
    # path: list of segments after crate
    for n in range(len(path),0,-1):
        f=modfile.get(tuple(path[:n]))
        if f:
            rest=path[n:]
            if rest and rest[0] not in defs[f]:
                # maybe reexport: search subtree
                for g,mp in fmod.items():
                    if mp[:n]==path[:n] and rest[0] in defs[g] and g!=f: return g
            return f
    return None
edges=collections.defaultdict(set)
for f,s in src.items():
    mp=fmod[f]
    # expand use groups roughly: capture crate::... and super::... paths
    for m in re.finditer(r'\b(crate|super)((?:::[A-Za-z_0-9]+)+)(::\{([^}]*)\})?',s):
        base=m.group(1); segs=m.group(2).strip(':').split('::')
        if base=='super':
            parent=mp[:-1] if not f.endswith('mod.rs') else mp[:-1]
            segs=parent+segs
        names=[x.strip().split('::')[0].split(' as ')[0] for x in (m.group(4) or '').split(',') if x.strip()] or [None]
        for nm in names:
            p=segs+([nm] if nm and nm not in ('self','*') else [])
            t=resolve(p)
            if t and t!=f: edges[f].add(t)
# SCC
idx={};low={};st=[];on=set();out=[];c=[0]
sys.setrecursionlimit(10000)
def sc(v):
    idx[v]=low[v]=c[0];c[0]+=1;st.append(v);on.add(v)
    for w in edges[v]:
        if w not in idx: sc(w);low[v]=min(low[v],low[w])
        elif w in on: low[v]=min(low[v],idx[w])
    if low[v]==idx[v]:
        comp=[]
        while True:
            w=st.pop();on.discard(w);comp.append(w)
            if w==v:break
        if len(comp)>1: out.append(comp)
for v in files:
    if v not in idx: sc(v)
for comp in out:
    print("cycle:", sorted(comp))
    for a in comp:
        for b in edges[a]:
            if b in comp: print("   ",a,"->",b)
print(len(out),"import cycles between files of src/")
sys.exit(1 if out else 0)
