// DOM helpers. Every piece of text from a log (names, notes, tags, server messages)
// goes in through textContent or attributes, never innerHTML, so it cannot run as markup.

// Returns a new element; `props` sets attributes (on*-handlers as listeners,
// `text` as textContent), `children` are nodes or strings (strings become text nodes).
export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'text') node.textContent = String(value);
    else if (key.startsWith('on') && typeof value === 'function') node.addEventListener(key.slice(2), value);
    else if (key === 'dataset') Object.assign(node.dataset, value);
    else if (value === true) node.setAttribute(key, '');
    else node.setAttribute(key, String(value));
  }
  append(node, children);
  return node;
}

// Appends nodes or strings (as text), flattening arrays and skipping null.
export function append(parent, children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    parent.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return parent;
}

// Empties a node and fills it with the given children.
export function replace(parent, ...children) {
  parent.replaceChildren();
  return append(parent, children);
}

// A labelled form field; returns {wrapper, input}. `type` 'select' takes `options`
// as [value, label] pairs, 'textarea' makes a textarea.
let fieldCounter = 0;
export function field(label, name, { type = 'text', value = '', options = [], ...rest } = {}) {
  const id = `f-${name}-${++fieldCounter}`;
  let input;
  if (type === 'select') {
    input = el('select', { id, name, ...rest },
      options.map(([v, l]) => el('option', { value: v, text: l, selected: String(v) === String(value) })));
  } else if (type === 'textarea') {
    input = el('textarea', { id, name, rows: 3, ...rest });
    input.value = value ?? '';
  } else {
    input = el('input', { id, name, type, ...rest });
    if (value !== undefined && value !== null) input.value = String(value);
  }
  const wrapper = el('div', { class: 'field' }, el('label', { for: id, text: label }), input);
  return { wrapper, input };
}

// A message box (role=alert for errors so screen readers announce it).
export function notice(kind, ...children) {
  return el('div', { class: `notice notice-${kind}`, role: kind === 'error' ? 'alert' : 'status' }, ...children);
}
