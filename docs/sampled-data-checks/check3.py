import numpy as np, pickle, math
st = pickle.load(open("/tmp/sdc/steps.pkl","rb")); d = pickle.load(open("/tmp/sdc/run1.pkl","rb"))
r0=0.4; gam=(1-2*r0)/(1-r0); sig,om,h=-4.0,4.0,1e-3; z=abs(sig)*h; beta=(1-math.exp(-z))/z; ez=math.exp(-z)
A=lambda key: np.array([s[key] for s in st])
K=len(st); tail=slice(K//3,None)
ell, ellp = A("nL").max(), A("nLi").max(); mi = np.array([s["Minv"] for s in st]).max(0)
rhob = A("rho").max()
def consts(sl):
    return dict(psip=A("psip")[sl].max(), psimin=A("psi")[sl].min(), dpsi=A("dpsi")[sl].max(), psimax=A("psi")[sl].max())
Cw, Ct = consts(slice(None)), consts(tail)
print("tube (run estimates): |L|<=%.4g |L^-1|<=%.4g cond=%.3g rho_bar=%.3g sqrt(Minv_ii)max=%s"%(ell,ellp,ell*ellp,rhob,np.round(np.sqrt(mi),3)))
print("whole run:",{k:round(v,4) for k,v in Cw.items()}); print("last 2/3:",{k:round(v,4) for k,v in Ct.items()})
g=math.sqrt(1+rhob); dd=1/(1-h*h*om**2)
pm=1/((1+r0)*(1+rhob)); pp=1/((1-r0)*(1-rhob)); lam=max(abs(ez-beta*pm),abs(ez-beta*pp)); m=max(1.0,pp-ez); mbar=pm/gam-1
print(f"beta={beta:.6f} lam_u={lam:.6f} (gamma={gam:.4f}) m={m} mbar={mbar:.4f} g={g:.8f} g*e^-z={g*ez:.8f}")
def lin(C):
    a=lam+h*h*beta*om**2*dd*m; b=h*beta*om**2*dd; c=h*beta*m*dd; de=ez+h*h*beta*om**2*dd; bb=g*h*beta*dd*C["psip"]
    Am=g*np.array([[a,b],[c,de]]); rho_sp=max(abs(np.linalg.eigvals(Am)))
    Xi=np.linalg.solve(np.eye(2)-Am, bb*np.array([1,h]))
    return Am, rho_sp, Xi
for name,C in (("whole",Cw),("tail",Ct)):
    Am,sp,(Xinf,Xiinf)=lin(C)
    Xib=dd*(Xiinf+h*m*Xinf+h*h*C["psip"])
    marg = mbar*C["psimin"] - C["dpsi"] - om**2*Xib
    S = m*Xinf + h*(om**2*Xib + C["psip"])
    print(f"[{name}] spectral radius {sp:.6f}  X_inf={Xinf:.5g} (c_min h={C['psimin']/gam*h:.4g})  Xi_inf={Xiinf:.4g}  sat-margin M_inf={marg:.4g} (>0 needed)")
    print(f"   sup|s_i| <= {np.round(np.sqrt(mi)*S,5)}  ->  e_i,inf <= {np.round(np.sqrt(mi)*S/abs(sig),5)}")
    print(f"   sharp (I12#): e_i,inf <= sqrt(m_i) X_inf/|sigma| = {np.round(np.sqrt(mi)*Xinf/abs(sig),5)}")
    print(f"   spec rough b_i = h psi_max sqrt(Minv_ii)/(gamma|sigma|) = {np.round(h*C['psimax']*np.sqrt(mi)/(gam*abs(sig)),5)}")
# comparison recursion from the initial state, whole-run constants
import sys
SHARP=len(sys.argv)>1
print('SHARP',SHARP)
C=Cw; X=st[0]["X0"]; Xi=0.0; b=np.abs(d["e"][0]).copy(); bs=[];Xs=[];bmax=[]
for k in range(K):
    Xib=dd*(Xi+h*m*X+h*h*C["psip"])
    Xn=g*max(lam*X+h*beta*(om**2*Xib+C["psip"]), ez*X+h*beta*(om**2*Xib+C["dpsi"]-mbar*C["psimin"]))
    S=np.sqrt(mi)*(max(X,Xn/g) if SHARP else (m*X+h*(om**2*Xib+C["psip"])))
    bnext=ez*b+h*beta*S; bmax.append(np.maximum(b, bnext)); b=bnext
    Xn=g*max(lam*X+h*beta*(om**2*Xib+C["psip"]), ez*X+h*beta*(om**2*Xib+C["dpsi"]-mbar*C["psimin"]))
    Xin=g*(ez*Xi+h*beta*(max(X,Xn/g) if SHARP else (m*X+h*(om**2*Xib+C["psip"]))))
    Xs.append(X); X,Xi=Xn,Xin
bmax=np.array(bmax); Xs=np.array(Xs); Xa=A("X0")
e=np.abs(d["e"][:K*10]).reshape(K,10,6).max(1)
print("comparison X_k >= |x_k| everywhere:", bool(np.all(Xs>=Xa-1e-12)), " min ratio |x|/X =", (Xa/Xs).max())
print("X_k bound at k=0,20,50,100,200,1000:", [round(Xs[i],4) for i in (0,20,50,100,200,1000)], "actual:", [round(Xa[i],4) for i in (0,20,50,100,200,1000)])
print("per-joint e bound holds:", bool(np.all(bmax>=e)), " max |e_i|/b_i per joint:", np.round((e/bmax).max(0),4))
print("max |e_i| whole run:", np.round(e.max(0),5)); print("max b_i(t):", np.round(bmax.max(0),4)); print("b_i at t=3s:", np.round(bmax[-1],5), " actual tail max", np.round(e[K//3:].max(0),6))
