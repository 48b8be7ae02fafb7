import collections,sys
V=[];F=[]
for l in open(sys.argv[1]):
    t=l.split('#')[0].split()
    if not t: continue
    if t[0]=='v': V.append(t[1:4])
    elif t[0]=='f': F.append([int(x.split('/')[0])-1 for x in t[1:]])
ec=collections.Counter()
for f in F:
    for k in range(len(f)):
        a,b=f[k],f[(k+1)%len(f)]; ec[(min(a,b),max(a,b))]+=1
B=[e for e,c in ec.items() if c==1]
par={}
def find(x):
    while par.setdefault(x,x)!=x: x=par[x]
    return x
for a,b in B: par[find(a)]=find(b)
loops=len(set(find(a) for a,b in B))
vf=collections.defaultdict(list)
for i,f in enumerate(F):
    for c in f: vf[c].append(i)
def fans(v):
    fs=vf[v]; p=list(range(len(fs)))
    def r(x):
        while p[x]!=x: x=p[x]
        return x
    by=collections.defaultdict(list)
    for li,fi in enumerate(fs):
        for c in F[fi]:
            if c!=v: by[c].append(li)
    for w,ls in by.items():
        for a in ls[1:]: p[r(a)]=r(ls[0])
    return len(set(r(i) for i in range(len(fs))))
nm=sum(1 for v in range(len(V)) if fans(v)>1)
par2=list(range(len(V)))
def f2(x):
    while par2[x]!=x: x=par2[x]
    return x
for f in F:
    for c in f[1:]: par2[f2(c)]=f2(f[0])
comps=collections.Counter(f2(v) for v in range(len(V)))
print(dict(V=len(V),F=len(F),boundary_edges=len(B),loops=loops,nonmanifold_vertices=nm,nonmanifold_edges=sum(1 for c in ec.values() if c>2),components=len(comps),sizes=sorted(comps.values(),reverse=True)))
