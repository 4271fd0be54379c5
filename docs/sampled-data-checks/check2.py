"""Per-step evaluation of the labelled inequalities (draft certificate) along the demo ZOH run."""
import numpy as np, pinrobust as pr, pinocchio as pin, pickle, math
d = pickle.load(open("/tmp/sdc/run1.pkl","rb"))
robot = pr.load_robot("ur5"); plant = pr.perturb_inertia(robot, (0.8, 1.4), seed=0)
unc = pr.Uncertainty.from_scaling(robot, (0.8, 1.4)); r0=unc.r0; gam=unc.gamma; k0=r0/(1-r0)
ref = pr.Sinusoid(np.array(robot.q0), 0.3, 0.3)
sig, om, h, P = -4.0, 4.0, 1e-3, 10; z=abs(sig)*h; beta=(1-math.exp(-z))/z; ez=math.exp(-z)
mn, dn = robot.model, robot.model.createData(); mt, dtt = plant.robot.model, plant.robot.model.createData()
t,q,v,e,ed,u = d["t"],d["q"],d["v"],d["e"],d["ed"],d["u"]
sym=lambda M: np.triu(M)+np.triu(M,1).T
Mh=lambda qq: sym(pin.crba(mn,dn,qq)); Mt=lambda qq: sym(pin.crba(mt,dtt,qq))
Nh=lambda qq,vv: pin.nonLinearEffects(mn,dn,qq,vv).copy(); Nt=lambda qq,vv: pin.nonLinearEffects(mt,dtt,qq,vv).copy()
def Uf(j): return ref(t[j])[2] + (sig**2+om**2)*e[j] - 2*sig*ed[j]
K = len(t)//P - 1; n=6
worst={}; 
def rec(name, lhs, rhs):
    r = lhs/rhs if rhs>0 else (0 if lhs==0 else np.inf)
    if name not in worst or r>worst[name][0]: worst[name]=(r,lhs,rhs)
steps=[]
for k in range(K):
    j0=P*k; j1=j0+P
    M0=Mh(q[j0]); L0=np.linalg.cholesky(M0); Li=np.linalg.inv(L0); ev=np.linalg.eigvalsh(M0)
    nL, nLi = math.sqrt(ev[-1]), 1/math.sqrt(ev[0]); Minv_d=np.diag(np.linalg.inv(M0))
    s0=ed[j0]-sig*e[j0]; x0=L0.T@s0; X0=np.linalg.norm(x0); xi0=np.linalg.norm(L0.T@e[j0])
    U0=Uf(j0); psi0=k0*nL*np.linalg.norm(U0)+unc.psi_n_bar_at(q[j0],v[j0],t[j0])/(1-r0); c0=psi0/gam
    alpha=min(1/h, c0/X0); a=alpha*s0; N0=Nh(q[j0],v[j0])
    mus=[];rhos=[];rM=[];rN=[];rU=[];rV=[];rr=[];xt=[];xis=[];psiN=[];dU=[];dN=[];Bs=[]
    for j in range(j0,j1+1):
        Mj=Mt(q[j]); B=Li@Mj@Li.T; R=Li@Mh(q[j])@Li.T; Bs.append(B)
        mus.append(np.linalg.eigvalsh(B)[[0,-1]]); rhos.append(np.abs(np.linalg.eigvalsh(R)-1).max())
        Nhj=Nh(q[j],v[j]); DN = Nt(q[j],v[j]) - Nhj   # D = 0 for this plant
        Uj=Uf(j)
        rU.append(L0.T@(Uj-U0)); rM.append(L0.T@U0-np.linalg.solve(B,L0.T@U0))
        rN.append(np.linalg.solve(B,Li@DN)); rV.append(np.linalg.solve(B,Li@(Nhj-N0)))
        # cross-check r against its definition via the true acceleration
        qdd=np.linalg.solve(Mj,u[j0]-Nt(q[j],v[j])); r_def = L0.T@(Uj-qdd) + np.linalg.solve(B,L0.T@a)
        rsum=rU[-1]+rM[-1]+rN[-1]+rV[-1]; assert np.linalg.norm(r_def-rsum)<1e-8*(1+np.linalg.norm(rsum)), (k,j)
        rr.append(np.linalg.norm(rsum)); xt.append(L0.T@(ed[j]-sig*e[j])); xis.append(np.linalg.norm(L0.T@e[j]))
        psiN.append(unc.psi_n_bar_at(q[j],v[j],t[j])/(1-r0)); dU.append(np.linalg.norm(Uj-U0)); dN.append(np.linalg.norm(Nhj-N0))
    mus=np.array(mus); mum,mup=mus[:,0].min(),mus[:,1].max(); rho=max(rhos)
    Lt_inv_norm=max(1/math.sqrt(np.linalg.eigvalsh(Mh(q[j]))[0]) for j in (j0,j1))
    # I1
    rec("I1a mu- >= (1-r0)(1-rho)", (1-r0)*(1-rho), mum); rec("I1b mu+ <= (1+r0)(1+rho)", mup, (1+r0)*(1+rho))
    # I4 frame change
    s1=ed[j1]-sig*e[j1]; x1=np.linalg.cholesky(Mh(q[j1])).T@s1; Xt1=np.linalg.norm(xt[-1])
    rec("I4 |x_k+1| <= sqrt(1+rho)|xt(t_k+1)|", np.linalg.norm(x1), math.sqrt(1+rho)*Xt1)
    rec("I4b |L_k+1^T e_k+1| <= sqrt(1+rho)|xi(t_k+1)|", np.linalg.norm(np.linalg.cholesky(Mh(q[j1])).T@e[j1]), math.sqrt(1+rho)*xis[-1])
    # I5-I8 (local: actual inter-sample differences in place of Lipschitz constants)
    kap=max(1/mum-1, 1-1/mup); kapA=1/((1-r0)*(1-rho))-1
    rec("I5 |r_U| <= |L_k| sup|U-U_k|", max(map(np.linalg.norm,rU)), nL*max(dU))
    rec("I6 |r_M| <= kappa_k |L_k||U_k|", max(map(np.linalg.norm,rM)), kap*nL*np.linalg.norm(U0))
    rec("I6' kappa_k <= 1/((1-r0)(1-rho))-1", kap, kapA)
    rec("I7 |r_N(t)| <= psi_N(t)/sqrt(1-rho)", max(np.linalg.norm(a_)/b_ for a_,b_ in zip(rN,psiN)) , 1/math.sqrt(1-rho))
    rec("I8 |r_V| <= |L^-1|/((1-r0)sqrt(1-rho)) sup|dN|", max(map(np.linalg.norm,rV)), Lt_inv_norm/((1-r0)*math.sqrt(1-rho))*max(dN))
    psi_plus = kapA*nL*np.linalg.norm(U0) + max(psiN)/math.sqrt(1-rho) + nL*max(dU) + Lt_inv_norm/((1-r0)*math.sqrt(1-rho))*max(dN)
    rbar=max(rr); rec("I9 rbar <= psi+_k", rbar, psi_plus)
    xib=max(xis)
    # I11 one step (with actual rbar and xi-bar, actual mu range, actual c_k)
    pm, pp = 1/mup, 1/mum; lam_u=max(abs(ez-beta*pm),abs(ez-beta*pp))
    G = lam_u*X0 if X0<=c0*h else max(lam_u*X0, ez*X0-beta*pm*c0*h)
    F = h*beta*(om**2*xib+rbar)
    rec("I11 |xt(t_k+1)| <= G_k(|x_k|) + h beta (w^2 xibar + rbar)", Xt1, G+F)
    # I12 crude in-period
    mi=max(1.0, pp-ez); Xsup=max(map(np.linalg.norm,xt))
    rec("I12 sup|xt| <= m|x_k| + h(w^2 xibar + rbar)", Xsup, mi*X0+h*(om**2*xib+rbar))
    y=min(X0,c0*h); Gam=max(abs(ez*X0-beta*y*pm),abs(ez*X0-beta*y*pp))
    rec("I12# sup|xt| <= max(|x_k|, Gamma_k + h beta F_k)", Xsup, max(X0, Gam+h*beta*(om**2*xib+rbar)))
    rec("I11# |xt(t_k+1)| <= Gamma_k + h beta F_k", Xt1, Gam+h*beta*(om**2*xib+rbar))
    rec("I13 |xi(t_k+1)| <= e^-z|xi_k| + h beta sup|xt|", xis[-1], ez*xi0+h*beta*Xsup)
    rec("I14 xibar <= (|xi_k| + h m|x_k| + h^2 rbar)/(1-h^2 w^2)", xib, (xi0+h*mi*X0+h*h*rbar)/(1-h*h*om**2))
    for jj,xx in enumerate(xt):
        sj=Li.T@xx
        for i in range(n): rec("I15 |s_i| <= sqrt(Minv_ii)|xt|", abs(sj[i]), math.sqrt(Minv_d[i])*np.linalg.norm(xx))
    # margin used by the saturated branch: psi+_k - p^- c_k  (negative = margin)
    steps.append(dict(k=k,X0=X0,c=c0,sat=X0>c0*h,rho=rho,mum=mum,mup=mup,psi=psi0,psip=psi_plus,rbar=rbar,xib=xib,U0=np.linalg.norm(U0),
        nL=nL,nLi=nLi,Minv=Minv_d,dpsi=psi_plus-psi0, marg=pm*c0-psi_plus-om**2*xib, Xsup=Xsup, dU=max(dU)/h, dN=max(dN)))
for kk,(r,l,rh) in sorted(worst.items()): print(f"{kk:62s} worst lhs/rhs = {r:.8f}   (lhs {l:.6g}, rhs {rh:.6g})")
pickle.dump(steps, open("/tmp/sdc/steps.pkl","wb"))
