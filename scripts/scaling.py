import sys
def program(steps, objects):
    cols = 7
    out = ["use std::tabletop", "", "scene {"]
    for k in range(objects):
        r, c = divmod(k, cols)
        x = 0.35 + 0.09 * r
        y = -0.27 + 0.09 * c
        out.append(f"  c{k}: cube {{ at: ({x:.2f}, {y:.2f}, 0.03) }}")
    out.append("}")
    plan, code = ["plan {"], ["code {"]
    n = 0
    k = 1
    while n < steps:
        n += 1
        plan.append(f"  {n}: pick c0")
        code.append(f"  step {n} {{ moveto(getpos(c0)) pick() }}")
        if n >= steps: break
        n += 1
        target = k % (objects - 1) + 1
        k += 1
        plan.append(f"  {n}: place c0 top c{target}")
        code.append(f"  step {n} {{ moveto(getpos(c{target}, top)) place() }}")
    plan.append("}"); code.append("}")
    return "\n".join(out + plan + code) + "\n"
steps, objects = int(sys.argv[1]), int(sys.argv[2])
sys.stdout.write(program(steps, objects))
