#!/usr/bin/env python3
"""A hostile corpus for the command line, kept apart from the test suite (spec/robustness.md):
about 150 malformed configurations, files and options, each run once. A panic (exit 101), a
hang (30 s) or an exit code other than 0, 1 or 2 is a defect; every message is printed for
review. Usage, from the checkout: cargo build --release && python3 .ci/hostile-corpus.py"""
import subprocess, os, sys, shutil
B = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else os.path.abspath("target/release/mpcc")
W = sys.argv[2] if len(sys.argv) > 2 else "/tmp/mpcc-hostile-corpus"
G = os.path.abspath("golden")
shutil.rmtree(W, ignore_errors=True); os.makedirs(W)
os.chdir(W)
BASE = {
 "path": 'kind = "line"\nstart = [0.0, 0.0]\nend = [5.0, 0.0]\n',
 "controller": 'horizon = 20\nu_max = 1.0\nv_max = 0.2\n',
 "weights": 'q_c = 100.0\nq_l = 1000.0\nq_theta = 1.0\nr = [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 2000.0]]\n',
 "simulation": 'max_steps = 60\n',
}
def cfg(**over):
    d = dict(BASE); d.update(over)
    s = ""
    if d.get("top"): s += d["top"] + "\n"
    if d.get("model"): s += "[model]\n" + d["model"] + "\n"
    if d.get("plant"): s += "[plant]\n" + d["plant"] + "\n"
    if d.get("path") is not None: s += "[path]\n" + d["path"] + "\n"
    if d.get("controller") is not None: s += "[controller]\n" + d["controller"] + "\n"
    if d.get("weights") is not None: s += "[controller.weights]\n" + d["weights"] + "\n"
    if d.get("contraction"): s += "[controller.contraction]\n" + d["contraction"] + "\n"
    if d.get("proc1"): s += "[controller.procedure1]\n" + d["proc1"] + "\n"
    if d.get("solver"): s += "[controller.solver]\n" + d["solver"] + "\n"
    if d.get("simulation") is not None: s += "[simulation]\n" + d["simulation"] + "\n"
    if d.get("extra"): s += d["extra"]
    return s
CTL = BASE["controller"]; W8 = BASE["weights"]
M4 = 'a = [[1.0,0,0.001,0],[0,1.0,0,0.001],[0,0,1.0,0],[0,0,0,1.0]]\nb = [[0.0,0],[0,0],[10.0,0],[0,10.0]]\nposition = [0, 1]\nts = 0.001\n'
C = "contraction"
cases = []
def add(name, text=None, args=("simulate",), files=None):
    cases.append((name, text, list(args), files or {}))
# controller fields
for v in ["0", "-3", "1.5", '"20"', "1000000000", "2"]: add(f"horizon={v}", cfg(controller=CTL.replace("horizon = 20", f"horizon = {v}")))
for v in ["0.0", "-1.0", "nan", "inf", "1e300", "1e-300"]: add(f"u_max={v}", cfg(controller=CTL.replace("u_max = 1.0", f"u_max = {v}")))
for v in ["0.0", "nan", "inf", "100.0", "1e-12"]: add(f"v_max={v}", cfg(controller=CTL.replace("v_max = 0.2", f"v_max = {v}")))
add("backend=RICCATI", cfg(controller=CTL + 'backend = "RICCATI"\n'))
add("backend=hpipm", cfg(controller=CTL + 'backend = "hpipm"\n'))
add("max_consecutive_failures=0", cfg(controller=CTL + 'max_consecutive_failures = 0\n'))
add("state_box lower>upper", cfg(controller=CTL + 'state_box = [[1,1,1,1,1,1,1,1],[0,0,0,0,0,0,0,0]]\n'))
add("state_box short", cfg(controller=CTL + 'state_box = [[-1,-1],[1,1]]\n'))
add("state_box excludes start", cfg(controller=CTL + 'state_box = [[10,-1,-1,-1,-1,-1,-1,-1],[11,1,1,1,1,1,1,1]]\n'))
# weights
for k,v in [("q_c","-1.0"),("q_c","nan"),("q_l","0.0"),("q_theta","-0.1"),("q_theta","inf")]: add(f"{k}={v}", cfg(weights=W8.replace(f"{k} = ", f"{k} = {v} #")))
add("r 2x2", cfg(weights=W8.replace("r = [[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 2000.0]]", "r = [[5.0,0],[0,5.0]]")))
add("r asym", cfg(weights=W8.replace("[0.0, 5.0, 0.0]", "[1.0, 5.0, 0.0]")))
add("r indefinite", cfg(weights=W8.replace("[0.0, 0.0, 2000.0]", "[0.0, 0.0, -2000.0]")))
add("r ragged", cfg(weights=W8.replace("[0.0, 5.0, 0.0]", "[0.0, 5.0]")))
add("r string", cfg(weights=W8.replace("2000.0]]", '"x"]]')))
add("weights missing", cfg(weights=None))
# path
add("spline 1 wp", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0]]\n'))
add("spline dup wps", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[0.0,0.0],[0.0,0.0]]\n'))
add("spline nan", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[nan,1.0],[2.0,0.0]]\n'))
add("spline 3 cols", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0, 1.0],[1.0,1.0,1.0]]\n'))
add("spline huge", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[1e300,1.0]]\n'))
add("spline backtrack", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[5.0,0.0],[0.0,0.0],[5.0,0.0]]\n'))
add("spline knot spacing 0", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[5.0,0.0]]\n[path.options]\nmax_knot_spacing = 0.0\n'))
add("spline knot spacing tiny", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[5.0,0.0]]\n[path.options]\nmax_knot_spacing = 1e-9\n'))
add("spline max_knots 0", cfg(path='kind = "spline"\nwaypoints = [[0.0, 0.0],[5.0,0.0]]\n[path.options]\nmax_knots = 0\n'))
add("arc r=0", cfg(path='kind = "arc"\ncentre = [0.0,0.0]\nradius = 0.0\nstart_angle = 0.0\nsweep = 1.0\n'))
add("arc r<0", cfg(path='kind = "arc"\ncentre = [0.0,0.0]\nradius = -5.0\nstart_angle = 0.0\nsweep = 1.0\n'))
add("arc sweep 0", cfg(path='kind = "arc"\ncentre = [0.0,0.0]\nradius = 5.0\nstart_angle = 0.0\nsweep = 0.0\n'))
add("arc sweep 1000", cfg(path='kind = "arc"\ncentre = [0.0,0.0]\nradius = 5.0\nstart_angle = 0.0\nsweep = 1000.0\n'))
add("arc missing radius", cfg(path='kind = "arc"\ncentre = [0.0,0.0]\nstart_angle = 0.0\nsweep = 1.0\n'))
add("line zero length", cfg(path='kind = "line"\nstart = [1.0,1.0]\nend = [1.0,1.0]\n'))
add("line 1 coord", cfg(path='kind = "line"\nstart = [1.0]\nend = [1.0,1.0]\n'))
add("kind unknown", cfg(path='kind = "bezier"\n'))
add("kind missing", cfg(path='start = [0.0,0.0]\nend = [1.0,1.0]\n'))
add("segments gap", cfg(path='kind = "segments"\nspacing = 0.5\n[[path.segments]]\nkind = "line"\nstart = [0.0,0.0]\nend = [1.0,0.0]\n[[path.segments]]\nkind = "line"\nstart = [2.0,0.0]\nend = [3.0,0.0]\n'))
add("segments none", cfg(path='kind = "segments"\nspacing = 0.5\n'))
add("segments spacing 0", cfg(path='kind = "segments"\nspacing = 0.0\n[[path.segments]]\nkind = "line"\nstart = [0.0,0.0]\nend = [1.0,0.0]\n'))
add("segments spacing tiny", cfg(path='kind = "segments"\nspacing = 1e-9\n[[path.segments]]\nkind = "line"\nstart = [0.0,0.0]\nend = [1.0,0.0]\n'))
add("spline_file missing", cfg(path='kind = "spline_file"\nfile = "nope.csv"\n'))
add("spline_file dir", cfg(path='kind = "spline_file"\nfile = "."\n'))
add("spline_file zero", cfg(path='kind = "spline_file"\nfile = "/dev/zero"\n'))
add("spline_file badrow", cfg(path='kind = "spline_file"\nfile = "w.csv"\n'), files={"w.csv": "x,y\n0,0\n1,abc\n2,0\n"})
add("spline_file empty", cfg(path='kind = "spline_file"\nfile = "w.csv"\n'), files={"w.csv": ""})
add("spline_file 3col", cfg(path='kind = "spline_file"\nfile = "w.csv"\n'), files={"w.csv": "0,0,0\n1,1,1\n"})
add("spline_file semicolon", cfg(path='kind = "spline_file"\nfile = "w.csv"\n'), files={"w.csv": "0;0\n1;1\n2;0\n"})
add("spline_file crlf bom", cfg(path='kind = "spline_file"\nfile = "w.csv"\n'), files={"w.csv": "\ufeffx,y\r\n0,0\r\n5,0\r\n10,2\r\n"})
# model
add("model nonsquare", cfg(model=M4.replace("[0,0,0,1.0]]", "[0,0,0]]")))
add("model b empty", cfg(model=M4.replace("b = [[0.0,0],[0,0],[10.0,0],[0,10.0]]", "b = [[],[],[],[]]")))
add("model pos dup", cfg(model=M4.replace("position = [0, 1]", "position = [0, 0]")))
add("model pos neg", cfg(model=M4.replace("position = [0, 1]", "position = [-1, 1]")))
add("model pos 1", cfg(model=M4.replace("position = [0, 1]", "position = [0]")))
add("model ts 0", cfg(model=M4.replace("ts = 0.001", "ts = 0.0")))
add("model ts neg", cfg(model=M4.replace("ts = 0.001", "ts = -1.0")))
add("model a nan", cfg(model=M4.replace("[[1.0,0", "[[nan,0")))
add("model unstable", cfg(model=M4.replace("[[1.0,0", "[[10.0,0")))
add("model b zero", cfg(model=M4.replace("[10.0,0],[0,10.0]", "[0.0,0],[0,0.0]")))
add("model equilibrium wrong", cfg(model=M4 + "equilibrium = [[1.0,0.0]]\n"))
add("model with plant", cfg(model=M4, plant="ts = 0.001\n"))
add("model r wrong size", cfg(model=M4.replace("b = [[0.0,0],[0,0],[10.0,0],[0,10.0]]", "b = [[0.0],[0],[10.0],[10.0]]")))
add("plant k neg", cfg(plant="k = -1.0\n"))
add("plant ts 1", cfg(plant="ts = 1.0\n"))
add("plant tau 0", cfg(plant="tau = 0.0\n"))
add("plant unknown", cfg(plant="mass = 1.0\n"))
# contraction
add("contr both", cfg(contraction='p_diag = [1,1,1,1,1,1,1,1]\np_matrix = [[1.0]]\np=100.0\nalpha=0.5\nalpha_tilde=100.0\n'))
add("contr neither", cfg(contraction='p=100.0\nalpha=0.5\nalpha_tilde=100.0\n'))
add("contr alpha 1", cfg(contraction='p_diag = [1,1,1,1,1,1,1,1]\np=100.0\nalpha=1.0\nalpha_tilde=100.0\n'))
add("contr alpha 0", cfg(contraction='p_diag = [1,1,1,1,1,1,1,1]\np=100.0\nalpha=0.0\nalpha_tilde=100.0\n'))
add("contr at neg", cfg(contraction='p_diag = [1,1,1,1,1,1,1,1]\np=100.0\nalpha=0.5\nalpha_tilde=-1.0\n'))
add("contr p 0", cfg(contraction='p_diag = [1,1,1,1,1,1,1,1]\np=0.0\nalpha=0.5\nalpha_tilde=100.0\n'))
add("contr pdiag neg", cfg(contraction='p_diag = [1,1,1,1,1,1,1,-1]\np=100.0\nalpha=0.5\nalpha_tilde=100.0\n'))
add("contr pmatrix asym", cfg(contraction='p_matrix = [[1,0.5,0,0,0,0,0,0],[0,1,0,0,0,0,0,0],[0,0,1,0,0,0,0,0],[0,0,0,1,0,0,0,0],[0,0,0,0,1,0,0,0],[0,0,0,0,0,1,0,0],[0,0,0,0,0,0,1,0],[0,0,0,0,0,0,0,1]]\np=100.0\nalpha=0.5\nalpha_tilde=100.0\n'))
add("contr ok audit", cfg(contraction='p_diag = [1,1,1,1,1,1,1,1]\np=100.0\nalpha=0.5\nalpha_tilde=100.0\n'), args=("audit",))
add("contr none audit", cfg(), args=("audit",))
add("proc1 max_iter 0", cfg(proc1="max_iter = 0\n"))
add("proc1 eps neg", cfg(proc1="eps_u = -1.0\n"))
add("solver tol 0", cfg(solver="tol = 0.0\n"))
add("solver max_iter 0", cfg(solver="max_iter = 0\n"))
add("solver max_iter huge", cfg(solver="max_iter = 100000000000\n"))
add("sim max_steps 0", cfg(simulation="max_steps = 0\n"))
add("sim max_steps neg", cfg(simulation="max_steps = -5\n"))
add("sim max_steps huge", cfg(simulation="max_steps = 1000000000000\n"))
add("unknown table", cfg(extra="[foo]\nbar = 1\n"))
add("dup key", cfg(controller=CTL + "horizon = 30\n"))
add("empty file", "")
add("binary", "\x00\x01\x02\xff")
add("deep nesting", "a = " + "["*5000 + "]"*5000 + "\n")
add("long line", cfg(controller=CTL.replace("v_max = 0.2", "v_max = " + "9"*5000)))
add("utf16", None, files={"c.toml": None})
# CLI
add("export step 0", cfg(), args=("export-qp","--step","0","--out","q.json"))
add("export step huge", cfg(), args=("export-qp","--step","100000","--out","q.json"))
add("export step -1", cfg(), args=("export-qp","--step","-1","--out","q.json"))
add("export out dir", cfg(), args=("export-qp","--step","1","--out","."))
add("export out nodir", cfg(), args=("export-qp","--step","1","--out","/nonexistent/q.json"))
add("simulate out is file", cfg(), args=("simulate","--out","c.toml"))
add("simulate out devnull", cfg(), args=("simulate","--out","/dev/null"))
add("compare missing", None, args=("compare","a.csv","b.csv"))
add("compare empty", None, args=("compare","e.csv","e.csv"), files={"e.csv": ""})
add("compare header only", None, args=("compare","h.csv",G+"/table3_qc10_qt10.csv"), files={"h.csv": "k,t,x,y\n"})
add("compare tol nan", None, args=("compare","--tol","nan",G+"/table3_qc10_qt10.csv",G+"/table3_qc10_qt10.csv"))
add("compare tol inf", None, args=("compare","--tol","inf",G+"/table3_qc10_qt10.csv",G+"/table3_qc10_qt10.csv"))
add("compare row-tol neg", None, args=("compare","--row-tol","-1",G+"/table3_qc10_qt10.csv",G+"/table3_qc10_qt10.csv"))
add("compare golden vs other", None, args=("compare",G+"/table3_qc10_qt10.csv",G+"/table3_qc1000_qt0.1.csv"))
add("compare dir", None, args=("compare",".","."))
add("compare zero", None, args=("compare","/dev/zero","/dev/zero"))
add("compare traversal neg", None, args=("compare","--metrics","--traversal-samples","-1",G+"/table3_qc10_qt10.csv",G+"/table3_qc10_qt10.csv"))
add("calibrate lo>hi", None, args=("calibrate","--lo","0.3","--hi","0.1"))
add("calibrate it 0", None, args=("calibrate","--iterations","0"))
add("calibrate it huge", None, args=("calibrate","--iterations","1000000"))
add("calibrate lo nan", None, args=("calibrate","--lo","nan"))
add("sweep q_c empty", None, args=("sweep","--q-c",""))
add("sweep q_c neg", None, args=("sweep","--q-c","-1"))
add("sweep v_max 0", None, args=("sweep","--v-max","0"))
add("sweep q_c junk", None, args=("sweep","--q-c","1,,2"))
add("sweep out file", None, args=("sweep","--q-c","1","--q-theta","1","--out","f.txt"), files={"f.txt": "x"})
add("conf check missing", None, args=("conformance","check","nodir"))
add("conf check empty", None, args=("conformance","check","emptyd"), files={"emptyd/": None})
add("conf check garbage", None, args=("conformance","check","--vectors",G+"/vectors","gd"), files={"gd/": None, "gd/eq1_xy_table.json": "{not json"})
add("conf check vectors missing", None, args=("conformance","check","--vectors","nov","gd2"), files={"gd2/": None})
add("conf answers into golden", None, args=("conformance","answers",G+"/vectors"))
add("reproduce out file", None, args=("reproduce","--out","f2.txt"), files={"f2.txt": "x"})
add("reproduce disc bad", None, args=("reproduce","--discretisation","rk4"))
add("reproduce backend bad", None, args=("reproduce","--backend","osqp"))
add("bench repeats 0", None, args=("bench","--repeats","0"))
add("audit config missing", None, args=("audit","--config","nope.toml"))
add("audit config dir", None, args=("audit","--config","."))
add("unknown subcommand", None, args=("frobnicate",))
add("no args", None, args=())
res = []
for i,(name,text,args,files) in enumerate(cases):
    d = os.path.join(W, f"c{i}"); os.makedirs(d)
    for f,c in files.items():
        p = os.path.join(d,f)
        if f.endswith("/"): os.makedirs(p, exist_ok=True); continue
        if c is None and f == "c.toml":
            open(p,"wb").write(cfg().encode("utf-16"))
        else:
            open(p,"w").write(c)
    if text is not None:
        open(os.path.join(d,"c.toml"),"w").write(text)
    a = list(args)
    if a and a[0] in ("simulate","audit","export-qp") and "--config" not in a:
        a = [a[0], "--config", "c.toml"] + a[1:]
        if a[0] == "simulate" and "--out" not in a: a += ["--out","o"]
    try:
        p = subprocess.run([B]+a, cwd=d, capture_output=True, timeout=30)
        rc, err, out = p.returncode, p.stderr.decode(errors="replace"), p.stdout.decode(errors="replace")
    except subprocess.TimeoutExpired:
        rc, err, out = "TIMEOUT", "", ""
    res.append((name, rc, err.strip()[:600], out.strip()[-300:]))
    print(f"### {name} rc={rc}\n  ERR: {err.strip()[:600]}\n  OUT: {out.strip()[-200:]}", flush=True)

bad = [r for r in res if r[1] not in (0, 1, 2)]
print(f"{len(res)} cases: {sum(r[1] == 2 for r in res)} errors, {sum(r[1] in (0, 1) for r in res)} ran, {len(bad)} defects")
sys.exit(1 if bad else 0)
