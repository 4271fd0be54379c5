import numpy as np, pinrobust as pr, pinocchio as pin, pickle, math
d = pickle.load(open("/tmp/sdc/run1.pkl","rb"))
robot = pr.load_robot("ur5"); plant = pr.perturb_inertia(robot, (0.8, 1.4), seed=0)
unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4)); r0=unc.r0; gam=unc.gamma
ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3)
sig, om, h, dt = -4.0, 4.0, 1e-3, 1e-4; P = 10
mn, dn = robot.model, robot.model.createData(); mt, dtt = plant.robot.model, plant.robot.model.createData()
t,q,v,e,ed,u = d["t"],d["q"],d["v"],d["e"],d["ed"],d["u"]
print("u constant in blocks:", np.abs(u[1:10]-u[0]).max(), np.abs(u[10]-u[9]).max())
def Mh(qq): M=pin.crba(mn,dn,qq); return np.triu(M)+np.triu(M,1).T
def Mt(qq): M=pin.crba(mt,dtt,qq); return np.triu(M)+np.triu(M,1).T
Nh=lambda qq,vv: pin.nonLinearEffects(mn,dn,qq,vv).copy()
Nt=lambda qq,vv: pin.nonLinearEffects(mt,dtt,qq,vv).copy()
def Ufun(j):
    yd,yv,ya = ref(t[j]); return ya + (sig**2+om**2)*e[j] - 2*sig*ed[j]
K = len(t)//P - 1
rows=[]
for k in range(K):
    j0=10*k; j1=j0+P
    M0=Mh(q[j0]); L0=np.linalg.cholesky(M0); Li=np.linalg.inv(L0)
    s0 = ed[j0]-sig*e[j0]; x0 = L0.T@s0; X0=np.linalg.norm(x0)
    U0=Ufun(j0); nL=math.sqrt(np.linalg.eigvalsh(M0)[-1]); nLi=1/math.sqrt(np.linalg.eigvalsh(M0)[0])
    psiN0 = unc.psi_n_bar_at(q[j0],v[j0],t[j0])/(1-r0)
    psi0 = r0/(1-r0)*nL*np.linalg.norm(U0) + psiN0
    c0 = psi0/gam
    # check law: u0 == Nh + M0 (U0 + a)
    a = min(1.0, c0*h/X0)*s0/h if X0>0 else 0*s0
    ulaw = Nh(q[j0],v[j0]) + M0@(U0+a)
    mus=[]; rr=[]; xis=[]; rhos=[]; psiNs=[]
    N0=Nh(q[j0],v[j0])
    for j in range(j0, j1+1):
        Mj = Mt(q[j]); Mhj=Mh(q[j])
        B = Li@Mj@Li.T; mus.append(np.linalg.eigvalsh(B)[[0,-1]])
        rhos.append(np.abs(np.linalg.eigvalsh(Li@Mhj@Li.T)-1).max())
        qdd = np.linalg.solve(Mj, u[j0]-Nt(q[j],v[j]))
        Uj=Ufun(j); eps = Uj + a - qdd
        # r = L0^T eps - [I-(I+Dt)^-1] L0^T a  == L0^T(eps - a) + (I+Dt)^-1 L0^T a
        r = L0.T@(eps - a) + np.linalg.solve(B, L0.T@a)
        rr.append(np.linalg.norm(r)); xis.append(np.linalg.norm(L0.T@e[j]))
        psiNs.append(unc.psi_n_bar_at(q[j],v[j],t[j])/(1-r0))
    mus=np.array(mus)
    s1 = ed[j1]-sig*e[j1]; xt1 = L0.T@s1; M1=Mh(q[j1]); x1 = np.linalg.cholesky(M1).T@s1
    rows.append(dict(k=k,X0=X0,c=c0,sat=X0>c0*h,lawerr=np.abs(ulaw-u[j0]).max()/np.abs(u[j0]).max(),
        mumin=mus[:,0].min(),mumax=mus[:,1].max(),rho=max(rhos),rbar=max(rr),xibar=max(xis),
        Xt1=np.linalg.norm(xt1),X1=np.linalg.norm(x1),nL=nL,nLi=nLi,U0=np.linalg.norm(U0),psi=psi0,psiNmax=max(psiNs),psiN0=psiN0))
pickle.dump(rows, open("/tmp/sdc/rows1.pkl","wb"))

keys=list(rows[0].keys())
A={kk:np.array([r[kk] for r in rows],dtype=float) for kk in keys}
for kk in keys: print(f"{kk:8s} min {A[kk].min():.4g} max {A[kk].max():.4g} mean {A[kk].mean():.4g}")
for r in rows[:12]: print({kk:(round(float(vv),5)) for kk,vv in r.items()})
